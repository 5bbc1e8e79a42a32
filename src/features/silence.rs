//! Silence threshold from the energy histogram (paper, section 3.2), made robust.
//!
//! The histogram has fixed absolute bins (dB of mean-square power, from the power floor up
//! 200 dB), so the same code serves a batch over a whole file, a calibration period and a
//! slowly fading histogram for adaptive streaming. Frames at the power floor (digital silence)
//! are silent by definition and are left out: they would form a spike far below the real noise
//! floor and win the "silence peak". After Gaussian smoothing the two highest well-separated
//! modes give the threshold as the mean of their energies; a single mode, or none, falls back to
//! the rules of [`SilenceConfig`].

use super::config::{FrontEndConfig, SilenceConfig};

/// Decibels per natural-log unit of power: `10 / ln 10`.
const DB_PER_NEPER: f32 = 4.342_944_8;
/// Span of the histogram above the power floor.
const RANGE_DB: f32 = 200.0;

/// Converts a level in dB of mean-square power to the front end's log-energy unit (`ln`).
pub fn db_to_log_energy(db: f32) -> f32 {
    db / DB_PER_NEPER
}

/// Converts a log energy (`ln` of mean square) to dB.
pub fn log_energy_to_db(log_energy: f32) -> f32 {
    log_energy * DB_PER_NEPER
}

/// Threshold on log energy (natural log of mean square, as in `RawFrame[0]`) that separates
/// silent from voiced frames: frames at or above it are voiced.
pub fn silence_threshold(log_energies: &[f32], cfg: &FrontEndConfig) -> f32 {
    let mut histogram = EnergyHistogram::new(cfg);
    for &e in log_energies {
        histogram.add(e);
    }
    histogram.threshold()
}

/// An energy histogram with preallocated buffers; `add`, `decay` and `threshold` never allocate.
#[derive(Clone, Debug)]
pub struct EnergyHistogram {
    settings: SilenceConfig,
    floor_db: f32,
    counts: Vec<f32>,
    smoothed: Vec<f32>,
    kernel: Vec<f32>,
}

impl EnergyHistogram {
    /// An empty histogram for the silence settings and power floor of `cfg`.
    pub fn new(cfg: &FrontEndConfig) -> Self {
        let s = cfg.silence.clone();
        let bins = libm::ceilf(RANGE_DB / s.bin_db) as usize;
        let sigma_bins = s.smoothing_db / s.bin_db;
        let half = libm::ceilf(3.0 * sigma_bins) as usize;
        let kernel = (0..=2 * half)
            .map(|i| {
                let x = i as f32 - half as f32;
                if sigma_bins > 0.0 {
                    libm::expf(-0.5 * x * x / (sigma_bins * sigma_bins))
                } else {
                    1.0
                }
            })
            .collect();
        Self {
            floor_db: log_energy_to_db(libm::logf(cfg.power_floor)),
            counts: vec![0.0; bins],
            smoothed: vec![0.0; bins],
            kernel,
            settings: s,
        }
    }

    /// Removes all counts.
    pub fn clear(&mut self) {
        self.counts.iter_mut().for_each(|c| *c = 0.0);
    }

    /// Counts one frame's log energy (frames at the power floor are ignored).
    pub fn add(&mut self, log_energy: f32) {
        let offset = (log_energy_to_db(log_energy) - self.floor_db) / self.settings.bin_db;
        // Offsets below half a bin are the floor itself: digital silence.
        if offset.is_nan() || offset < 0.5 {
            return;
        }
        let bin = (offset as usize).min(self.counts.len() - 1);
        self.counts[bin] += 1.0;
    }

    /// Multiplies all counts by `factor` (an exponentially fading histogram).
    pub fn decay(&mut self, factor: f32) {
        for c in &mut self.counts {
            *c *= factor;
            // Keep far-faded bins out of the denormal range, which is slow on some CPUs.
            if *c < 1e-20 {
                *c = 0.0;
            }
        }
    }

    /// Total weight of the counted frames.
    pub fn total(&self) -> f32 {
        self.counts.iter().sum()
    }

    /// The silence threshold for the frames counted so far, in log-energy units.
    pub fn threshold(&mut self) -> f32 {
        db_to_log_energy(self.threshold_db())
    }

    fn threshold_db(&mut self) -> f32 {
        self.threshold_db_with(LoneMode::ByLevel)
    }

    fn threshold_db_with(&mut self, lone: LoneMode) -> f32 {
        self.smooth();
        threshold_from_smoothed(
            &self.smoothed,
            0..self.smoothed.len(),
            &self.settings,
            self.floor_db,
            lone,
        )
    }

    /// [`threshold`](Self::threshold) for a stream that has heard one mode only: that mode is
    /// taken for the noise floor whatever its level (see [`LoneMode::Noise`]).
    pub fn threshold_lone_noise(&mut self) -> f32 {
        db_to_log_energy(self.threshold_db_with(LoneMode::Noise))
    }

    fn smooth(&mut self) {
        let half = self.kernel.len() / 2;
        let n = self.counts.len();
        for (i, out) in self.smoothed.iter_mut().enumerate() {
            let mut sum = 0.0f32;
            let lo = i.saturating_sub(half);
            let hi = (i + half).min(n - 1);
            for j in lo..=hi {
                sum += self.counts[j] * self.kernel[j + half - i];
            }
            *out = sum;
        }
    }
}

/// How a histogram with a single mode is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoneMode {
    /// A mode at or above `lone_mode_speech_db` is speech, one below it noise (batch analysis:
    /// a clip may hold speech only).
    ByLevel,
    /// The mode is the noise floor, whatever its level: a live stream hears the room before
    /// the person speaks, and a noisy room or a hot microphone can put the floor above
    /// `lone_mode_speech_db`. Speech then forms a second mode within a few pauses.
    Noise,
}

/// The threshold (dB) from a smoothed histogram `h`: the mean of the two highest well-separated
/// modes, or the lone-mode rules. Only bins in `occupied` are looked at; when the others are
/// zero and `min_peak_fraction > 0` the result is that of scanning all bins (zero bins are then
/// never peaks). It does not change when every bin is multiplied by the same positive factor.
fn threshold_from_smoothed(
    h: &[f32],
    occupied: core::ops::Range<usize>,
    s: &SilenceConfig,
    floor_db: f32,
    lone: LoneMode,
) -> f32 {
    match modes_of_smoothed(h, occupied, s, floor_db) {
        Modes::None => s.lone_mode_speech_db,
        Modes::Two { threshold_db, .. } => threshold_db,
        Modes::Lone(primary_db)
            if lone == LoneMode::ByLevel && primary_db >= s.lone_mode_speech_db =>
        {
            primary_db - 0.5 * s.lone_mode_gap_db
        }
        Modes::Lone(primary_db) => primary_db + 0.5 * s.lone_mode_gap_db,
    }
}

/// What a smoothed histogram holds.
enum Modes {
    /// Nothing counted.
    None,
    /// One mode, at this level (dB).
    Lone(f32),
    /// Two well-separated modes: the threshold between them and the louder one's level (dB).
    Two { threshold_db: f32, upper_db: f32 },
}

/// The modes of a smoothed histogram `h`, as [`threshold_from_smoothed`] reads them.
fn modes_of_smoothed(
    h: &[f32],
    occupied: core::ops::Range<usize>,
    s: &SilenceConfig,
    floor_db: f32,
) -> Modes {
    let Some((primary, primary_height)) = h[occupied.clone()].iter().copied().enumerate().fold(
        None,
        |best: Option<(usize, f32)>, (i, v)| match best {
            Some((_, b)) if b >= v => best,
            _ if v > 0.0 => Some((i, v)),
            _ => best,
        },
    ) else {
        return Modes::None;
    };
    let primary = primary + occupied.start;

    let min_gap_bins = s.min_peak_gap_db / s.bin_db;
    let mut secondary: Option<(usize, f32)> = None;
    for i in occupied {
        let v = h[i];
        let is_peak = (i == 0 || v > h[i - 1]) && (i + 1 == h.len() || v >= h[i + 1]);
        if !is_peak || v < s.min_peak_fraction * primary_height {
            continue;
        }
        if i == primary || ((i as f32) - (primary as f32)).abs() < min_gap_bins {
            continue;
        }
        let (lo, hi) = if i < primary {
            (i, primary)
        } else {
            (primary, i)
        };
        let valley = h[lo..=hi].iter().copied().fold(f32::INFINITY, f32::min);
        if valley > s.max_valley_ratio * v {
            continue;
        }
        if secondary.is_none_or(|(_, best)| v > best) {
            secondary = Some((i, v));
        }
    }

    let primary_db = peak_db(h, primary, s.bin_db, floor_db);
    match secondary {
        Some((i, _)) => {
            let secondary_db = peak_db(h, i, s.bin_db, floor_db);
            Modes::Two {
                threshold_db: 0.5 * (primary_db + secondary_db),
                upper_db: primary_db.max(secondary_db),
            }
        }
        None => Modes::Lone(primary_db),
    }
}

/// Level of the peak at bin `i` of `h`, refined to sub-bin precision by a parabola through it
/// and its neighbours.
fn peak_db(h: &[f32], i: usize, bin_db: f32, floor_db: f32) -> f32 {
    let mut offset = 0.0;
    if i > 0 && i + 1 < h.len() {
        let (l, c, r) = (h[i - 1], h[i], h[i + 1]);
        let curvature = l - 2.0 * c + r;
        if curvature < 0.0 {
            offset = (0.5 * (l - r) / curvature).clamp(-0.5, 0.5);
        }
    }
    floor_db + (i as f32 + 0.5 + offset) * bin_db
}

/// Stored weights are turned back into true weights once the pending fade falls below this.
const RESCALE_BELOW: f32 = 1e-20;

/// The exponentially fading histogram of adaptive streaming: the threshold of
/// [`EnergyHistogram`] after every frame, at a fraction of its cost.
///
/// The smoothed histogram is kept up to date as frames arrive (smoothing is linear: one frame
/// adds the Gaussian kernel around its bin), and fading is one pending factor: stored weights
/// are true weights divided by it, and are rescaled only when it gets small. Peak picking does
/// not depend on a common factor and looks only at bins that ever held a frame. So the
/// threshold has the same definition as `EnergyHistogram`'s on the same faded counts and
/// differs only by float rounding (the convolution is accumulated, not recomputed); faded-out
/// bins (below 1e-20) are zeroed at rescaling instead of every frame. Allocates only in `new`.
#[derive(Clone, Debug)]
pub struct FadingHistogram {
    settings: SilenceConfig,
    floor_db: f32,
    smoothed: Vec<f32>,
    kernel: Vec<f32>,
    /// True weight = stored weight * `pending`.
    pending: f32,
    /// Bins that may be non-zero in `smoothed`.
    occupied: core::ops::Range<usize>,
    /// How a single mode is read.
    lone: LoneMode,
}

impl FadingHistogram {
    /// An empty histogram for the silence settings and power floor of `cfg`.
    pub fn new(cfg: &FrontEndConfig) -> Self {
        let base = EnergyHistogram::new(cfg);
        Self {
            settings: base.settings,
            floor_db: base.floor_db,
            smoothed: base.smoothed,
            kernel: base.kernel,
            pending: 1.0,
            occupied: 0..0,
            lone: LoneMode::ByLevel,
        }
    }

    /// How a histogram with one mode is read (default [`LoneMode::ByLevel`], as in batch).
    pub fn set_lone_mode(&mut self, lone: LoneMode) {
        self.lone = lone;
    }

    /// Removes all counts.
    pub fn clear(&mut self) {
        self.smoothed.iter_mut().for_each(|c| *c = 0.0);
        self.pending = 1.0;
        self.occupied = 0..0;
    }

    /// Counts one frame's log energy (frames at the power floor are ignored).
    pub fn add(&mut self, log_energy: f32) {
        let offset = (log_energy_to_db(log_energy) - self.floor_db) / self.settings.bin_db;
        if offset.is_nan() || offset < 0.5 {
            return;
        }
        let n = self.smoothed.len();
        let bin = (offset as usize).min(n - 1);
        let half = self.kernel.len() / 2;
        let lo = bin.saturating_sub(half);
        let hi = (bin + half).min(n - 1);
        let weight = 1.0 / self.pending;
        for (i, out) in self.smoothed[lo..=hi].iter_mut().enumerate() {
            *out += weight * self.kernel[lo + i + half - bin];
        }
        self.occupied = if self.occupied.is_empty() {
            lo..hi + 1
        } else {
            self.occupied.start.min(lo)..self.occupied.end.max(hi + 1)
        };
    }

    /// Multiplies all counts by `factor` (0 < factor <= 1).
    pub fn decay(&mut self, factor: f32) {
        self.pending *= factor;
        if self.pending < RESCALE_BELOW {
            self.rescale();
        }
    }

    /// Turns stored weights into true weights and zeroes the faded-out bins.
    fn rescale(&mut self) {
        let factor = self.pending;
        let (mut lo, mut hi) = (usize::MAX, 0);
        for (i, c) in self.smoothed.iter_mut().enumerate() {
            *c *= factor;
            if *c < RESCALE_BELOW {
                *c = 0.0;
            } else {
                lo = lo.min(i);
                hi = i + 1;
            }
        }
        self.occupied = if lo < hi { lo..hi } else { 0..0 };
        self.pending = 1.0;
    }

    /// The silence threshold for the frames counted so far, in log-energy units.
    pub fn threshold(&self) -> f32 {
        db_to_log_energy(threshold_from_smoothed(
            &self.smoothed,
            self.scan(),
            &self.settings,
            self.floor_db,
            self.lone,
        ))
    }

    /// The threshold between two well-separated modes and the level of the louder one
    /// (log-energy units), or `None` while the frames counted form one mode or none: what the
    /// histogram says on its own, without the lone-mode rules.
    pub fn two_modes(&self) -> Option<(f32, f32)> {
        match modes_of_smoothed(&self.smoothed, self.scan(), &self.settings, self.floor_db) {
            Modes::Two {
                threshold_db,
                upper_db,
            } => Some((db_to_log_energy(threshold_db), db_to_log_energy(upper_db))),
            Modes::Lone(_) | Modes::None => None,
        }
    }

    /// Becomes a copy of `other` (a histogram of the same front end, so of the same size)
    /// without its counts at or above `below` (log-energy units), allocating nothing.
    pub(crate) fn copy_below(&mut self, other: &FadingHistogram, below: f32) {
        let offset = (log_energy_to_db(below) - self.floor_db) / self.settings.bin_db;
        let cut = if offset.is_nan() || offset < 0.0 {
            0
        } else {
            (offset as usize).min(self.smoothed.len())
        };
        self.smoothed[..cut].copy_from_slice(&other.smoothed[..cut]);
        self.smoothed[cut..].fill(0.0);
        self.pending = other.pending;
        self.occupied = other.occupied.start.min(cut)..other.occupied.end.min(cut);
    }

    /// Bins peak picking looks at. With a zero peak fraction, empty bins can count as peaks:
    /// scan them all then.
    fn scan(&self) -> core::ops::Range<usize> {
        if self.settings.min_peak_fraction > 0.0 {
            self.occupied.clone()
        } else {
            0..self.smoothed.len()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn energies_db(levels: &[(f32, f32, usize)]) -> Vec<f32> {
        // Deterministic spread: a triangle-ish pattern around each level.
        let mut out = Vec::new();
        for &(centre, spread, count) in levels {
            for i in 0..count {
                let u = ((i * 7919) % 1000) as f32 / 1000.0 - 0.5;
                let v = ((i * 104_729) % 1000) as f32 / 1000.0 - 0.5;
                out.push(db_to_log_energy(centre + spread * (u + v)));
            }
        }
        out
    }

    #[test]
    fn bimodal_threshold_is_mean_of_peaks() {
        let cfg = FrontEndConfig::default();
        let e = energies_db(&[(-60.0, 4.0, 300), (-20.0, 8.0, 700)]);
        let t = log_energy_to_db(silence_threshold(&e, &cfg));
        assert!((t - -40.0).abs() < 2.0, "threshold {t} dB");
    }

    #[test]
    fn lone_modes_and_empty_input() {
        let cfg = FrontEndConfig::default();
        let speech = energies_db(&[(-25.0, 10.0, 500)]);
        let t = log_energy_to_db(silence_threshold(&speech, &cfg));
        assert!((t - -45.0).abs() < 2.0, "speech-only threshold {t} dB");
        let noise = energies_db(&[(-70.0, 3.0, 500)]);
        let t = log_energy_to_db(silence_threshold(&noise, &cfg));
        assert!((t - -50.0).abs() < 2.0, "silence-only threshold {t} dB");
        let t = log_energy_to_db(silence_threshold(&[], &cfg));
        assert_eq!(t, cfg.silence.lone_mode_speech_db);
        let floor = [libm::logf(cfg.power_floor); 100];
        let t = log_energy_to_db(silence_threshold(&floor, &cfg));
        assert_eq!(t, cfg.silence.lone_mode_speech_db);
    }

    #[test]
    fn fading_histogram_tracks_the_recomputed_threshold() {
        let cfg = FrontEndConfig::default();
        // Speech and pauses, then a louder talker, then digital silence: the threshold moves.
        let mut e = energies_db(&[(-60.0, 4.0, 300), (-20.0, 8.0, 700)]);
        e.extend(energies_db(&[(-45.0, 4.0, 200), (-10.0, 8.0, 900)]));
        e.extend([libm::logf(cfg.power_floor); 300]);
        let decay = libm::expf(-1.0 / 300.0);
        let mut exact = EnergyHistogram::new(&cfg);
        let mut fading = FadingHistogram::new(&cfg);
        assert_eq!(fading.threshold(), exact.threshold());
        let mut worst = 0.0f32;
        for &x in &e {
            exact.decay(decay);
            exact.add(x);
            fading.decay(decay);
            fading.add(x);
            let (a, b) = (exact.threshold(), fading.threshold());
            worst = worst.max((log_energy_to_db(a) - log_energy_to_db(b)).abs());
        }
        assert!(worst < 1e-3, "thresholds differ by up to {worst} dB");
        // Many time constants later the pending factor has been rescaled several times.
        for _ in 0..40_000 {
            exact.decay(decay);
            exact.add(e[500]);
            fading.decay(decay);
            fading.add(e[500]);
        }
        let (a, b) = (exact.threshold(), fading.threshold());
        assert!((log_energy_to_db(a) - log_energy_to_db(b)).abs() < 1e-3);
        fading.clear();
        assert_eq!(
            fading.threshold(),
            db_to_log_energy(cfg.silence.lone_mode_speech_db)
        );
    }
}
