//! One window of samples to one raw frame `[log_energy, c1..c12]`.
//!
//! The Hamming window is a function of time, `0.54 + 0.46 cos(pi t / h)` for `|t| <= h` (h =
//! half the window length), sampled at the exact times of the samples around the frame's centre.
//! When the centre falls on a sample this is the usual symmetric Hamming window of `2h + 1`
//! samples (401 at 16 kHz); otherwise it is the same curve shifted by a fraction of a sample.
//!
//! Batch and streaming both call [`FrameAnalyser::analyse`] on the same buffer contents, which is
//! what makes their outputs bit-identical.

use super::config::FrontEndConfig;
use super::fft::RealPowerSpectrum;
use super::filterbank::{cepstral_matrix, Band, FilterBank};
use super::timing::FrameTiming;
use super::{RawFrame, RAW_DIMS};
use crate::kernels::dot;

/// Windows for this many distinct centre phases are kept (standard rates need at most 4).
const CACHED_PHASES: usize = 8;

/// Hamming windows by centre phase, computed on first use into preallocated storage.
struct WindowCache {
    half_width: f64,
    reach: f64,
    len: usize,
    phases: Vec<u64>,
    weights: Vec<f32>,
    sums: Vec<WindowSums>,
    scratch: Vec<f32>,
}

impl WindowCache {
    fn new(timing: &FrameTiming) -> Self {
        let len = timing.buffer_len();
        Self {
            half_width: timing.half_width(),
            reach: libm::ceil(timing.half_width()),
            len,
            phases: Vec::with_capacity(CACHED_PHASES),
            weights: vec![0.0; CACHED_PHASES * len],
            sums: Vec::with_capacity(CACHED_PHASES),
            scratch: vec![0.0; len],
        }
    }

    /// The window for a centre `phase` samples after the buffer's sample `reach`, with its
    /// [`WindowSums`].
    fn get(&mut self, phase: f64) -> (&[f32], WindowSums) {
        let key = phase.to_bits();
        if let Some(i) = self.phases.iter().position(|&p| p == key) {
            return (
                &self.weights[i * self.len..(i + 1) * self.len],
                self.sums[i],
            );
        }
        let (half_width, reach) = (self.half_width, self.reach);
        if self.phases.len() < CACHED_PHASES {
            let i = self.phases.len();
            let slot = &mut self.weights[i * self.len..(i + 1) * self.len];
            let sums = fill_window(slot, half_width, reach, phase);
            self.phases.push(key);
            self.sums.push(sums);
            (slot, sums)
        } else {
            let sums = fill_window(&mut self.scratch, half_width, reach, phase);
            (&self.scratch, sums)
        }
    }
}

/// What a window's frames are normalised by.
#[derive(Clone, Copy)]
struct WindowSums {
    /// `1 / sum w^2`.
    inverse_power: f32,
    /// `sum w`.
    sum: f32,
}

/// Writes the Hamming window into `out`.
fn fill_window(out: &mut [f32], half_width: f64, reach: f64, phase: f64) -> WindowSums {
    let mut sum = 0.0f32;
    let mut power = 0.0f64;
    for (j, w) in out.iter_mut().enumerate() {
        let t = j as f64 - reach - phase;
        let value = if t.abs() <= half_width {
            0.54 + 0.46 * libm::cos(core::f64::consts::PI * t / half_width)
        } else {
            0.0
        };
        *w = value as f32;
        sum += *w;
        power += f64::from(*w) * f64::from(*w);
    }
    WindowSums {
        inverse_power: (1.0 / power) as f32,
        sum,
    }
}

/// Reusable state for analysing frames at one sample rate; allocates only in `new`.
pub struct FrameAnalyser {
    windows: WindowCache,
    spectrum: RealPowerSpectrum,
    power: Vec<f32>,
    /// Weights that turn the power spectrum into the energy (no warp applies to it).
    energy_weights: Vec<f32>,
    /// The bands of every candidate warp (vocal-tract-length normalisation), `warp_bands[i]`
    /// for `warps[i]`; `analyse` uses `warp_bands[active_warp]`.
    warps: Vec<f32>,
    warp_bands: Vec<Vec<Band>>,
    active_warp: usize,
    /// `1 / sum w^2` and the log energy of the last analysed frame, for
    /// [`FrameAnalyser::candidate_frames`].
    last_inverse_power: f32,
    last_log_energy: f32,
    log_mel: Vec<f32>,
    cepstra: Vec<f32>,
    floor: f32,
    remove_dc: bool,
    /// Bins `used_bins ..` have zero weight in every band and in the energy: their power is
    /// never computed.
    used_bins: usize,
}

impl FrameAnalyser {
    /// An analyser for `sample_rate`; the configuration must already be validated.
    pub fn new(sample_rate: u32, cfg: &FrontEndConfig) -> Self {
        Self::with_warps(sample_rate, cfg, &[1.0], 0)
    }

    /// An analyser that can compute its frames under each of the frequency warps `warps`
    /// (vocal-tract-length normalisation, [`super::vtln`]) from one FFT: `analyse` uses
    /// `warps[active]`, [`candidate_frames`](Self::candidate_frames) gives every warp's frame.
    /// The warps must already be checked ([`super::vtln::check_warp`]) and `warps` non-empty.
    pub fn with_warps(
        sample_rate: u32,
        cfg: &FrontEndConfig,
        warps: &[f32],
        active: usize,
    ) -> Self {
        let timing = FrameTiming::new(sample_rate, cfg);
        let fft_len = timing.buffer_len().next_power_of_two().max(4);
        let spectrum = RealPowerSpectrum::new(fft_len);
        let bins = spectrum.bins();
        let warp_bands: Vec<Vec<Band>> = warps
            .iter()
            .map(|&alpha| FilterBank::warped(cfg, sample_rate, fft_len, alpha).bands)
            .collect();
        let active = active.min(warps.len().saturating_sub(1));
        let energy_weights = FilterBank::new(cfg, sample_rate, fft_len).energy_weights;
        let band_end = warp_bands
            .iter()
            .flatten()
            .map(|b| b.first_bin + b.weights.len())
            .max()
            .unwrap_or(0);
        let energy_end = energy_weights
            .iter()
            .rposition(|&w| w != 0.0)
            .map_or(0, |k| k + 1);
        Self {
            windows: WindowCache::new(&timing),
            spectrum,
            power: vec![0.0; bins],
            used_bins: band_end.max(energy_end).clamp(1, bins),
            energy_weights,
            warps: warps.to_vec(),
            warp_bands,
            active_warp: active,
            last_inverse_power: 1.0,
            last_log_energy: 0.0,
            log_mel: vec![0.0; cfg.mel_bands],
            cepstra: cepstral_matrix(cfg),
            floor: cfg.power_floor,
            remove_dc: cfg.remove_dc,
        }
    }

    /// The candidate warps, as given to [`with_warps`](Self::with_warps).
    pub fn warps(&self) -> &[f32] {
        &self.warps
    }

    /// Index of the warp `analyse` uses.
    pub fn active_warp(&self) -> usize {
        self.active_warp
    }

    /// Makes `analyse` use candidate warp `index` (ignored when out of range). Allocates
    /// nothing.
    pub fn set_active_warp(&mut self, index: usize) {
        if index < self.warp_bands.len() {
            self.active_warp = index;
        }
    }

    /// The raw frame of the last [`analyse`](Self::analyse) call under every candidate warp,
    /// from the same power spectrum (no further FFT): `out[i]` for `warps()[i]`. The log
    /// energy does not depend on the warp. `out` must hold `warps().len()` frames.
    pub fn candidate_frames(&mut self, out: &mut [RawFrame]) {
        let used = self.used_bins;
        for (raw, bands) in out.iter_mut().zip(&self.warp_bands) {
            raw[0] = self.last_log_energy;
            cepstra_from(
                &self.power[..used],
                bands,
                self.last_inverse_power,
                self.floor,
                &mut self.log_mel,
                &self.cepstra,
                raw,
            );
        }
    }

    /// The raw frame of the last [`analyse`](Self::analyse) call under candidate warp `index`
    /// alone (see [`candidate_frames`](Self::candidate_frames)); the active warp's frame when
    /// `index` is out of range.
    pub fn candidate_frame(&mut self, index: usize) -> RawFrame {
        let bands = self
            .warp_bands
            .get(index)
            .unwrap_or(&self.warp_bands[self.active_warp]);
        let mut raw = [0.0f32; RAW_DIMS];
        raw[0] = self.last_log_energy;
        cepstra_from(
            &self.power[..self.used_bins],
            bands,
            self.last_inverse_power,
            self.floor,
            &mut self.log_mel,
            &self.cepstra,
            &mut raw,
        );
        raw
    }

    /// Length of the sample buffer `analyse` takes.
    pub fn buffer_len(&self) -> usize {
        self.windows.len
    }

    /// FFT length in samples.
    pub fn fft_len(&self) -> usize {
        self.spectrum.len()
    }

    /// Analyses one buffer of raw samples, [`FrameTiming::window_start`] to
    /// [`FrameTiming::window_end`] of the frame, whose centre has the given
    /// [`FrameTiming::phase`].
    pub fn analyse(&mut self, samples: &[f32], phase: f64) -> RawFrame {
        let (window, sums) = self.windows.get(phase);
        let inverse_power = sums.inverse_power;
        // The window-weighted mean is removed first, so the windowed frame has no DC: a DC
        // offset (cheap converters, some microphones) would otherwise count as energy in every
        // frame, and pauses would look voiced.
        let mean = if self.remove_dc && sums.sum > 0.0 {
            dot(samples, window) / sums.sum
        } else {
            0.0
        };
        // Bins above the filter bank (above 8 kHz: two thirds of them at 48 kHz) would only
        // add zero-weighted terms to the sums below.
        self.spectrum
            .compute_windowed_bins(samples, window, mean, &mut self.power, self.used_bins);
        let used = self.used_bins;

        let energy = dot(&self.power[..used], &self.energy_weights[..used]);
        let mut raw = [0.0f32; RAW_DIMS];
        raw[0] = safe_log(energy * inverse_power, self.floor);
        cepstra_from(
            &self.power,
            &self.warp_bands[self.active_warp],
            inverse_power,
            self.floor,
            &mut self.log_mel,
            &self.cepstra,
            &mut raw,
        );
        self.last_inverse_power = inverse_power;
        self.last_log_energy = raw[0];
        raw
    }
}

/// c1..c12 of one power spectrum through `bands` into `raw[1..]`.
fn cepstra_from(
    power: &[f32],
    bands: &[Band],
    inverse_power: f32,
    floor: f32,
    log_mel: &mut [f32],
    cepstra: &[f32],
    raw: &mut RawFrame,
) {
    for (log_mel, band) in log_mel.iter_mut().zip(bands) {
        let sum = dot(&power[band.first_bin..], &band.weights);
        *log_mel = safe_log(sum * inverse_power, floor);
    }
    let count = log_mel.len();
    for (c, row) in raw[1..].iter_mut().zip(cepstra.chunks_exact(count)) {
        *c = dot(log_mel, row);
    }
}

/// `ln(max(x, floor))`, finite for every input (NaN and overflow included).
fn safe_log(x: f32, floor: f32) -> f32 {
    libm::logf(x.max(floor).min(f32::MAX))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_centre_gives_the_symmetric_hamming_window() {
        let timing = FrameTiming::new(16_000, &FrontEndConfig::default());
        let mut cache = WindowCache::new(&timing);
        let (w, _) = cache.get(0.0);
        assert_eq!(w.len(), 402);
        for (n, &v) in w[..401].iter().enumerate() {
            let expected = 0.54 - 0.46 * (2.0 * std::f64::consts::PI * n as f64 / 400.0).cos();
            assert!((f64::from(v) - expected).abs() < 1e-6, "sample {n}");
        }
        assert_eq!(w[401], 0.0);
    }

    #[test]
    fn fractional_centre_shifts_the_window() {
        let timing = FrameTiming::new(22_050, &FrontEndConfig::default());
        let mut cache = WindowCache::new(&timing);
        let peak = |w: &[f32]| {
            w.iter()
                .enumerate()
                .fold(
                    (0, 0.0f32),
                    |best, (i, &v)| if v > best.1 { (i, v) } else { best },
                )
                .0
        };
        // Centre 0.25 sample after sample 276 of the buffer: the largest weight is at 276;
        // at 0.75 it is at 277.
        let early = peak(cache.get(0.25).0);
        let late = peak(cache.get(0.75).0);
        assert_eq!((early, late), (276, 277));
    }
}
