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
use super::filterbank::{cepstral_matrix, FilterBank};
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
    bank: FilterBank,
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
        let timing = FrameTiming::new(sample_rate, cfg);
        let fft_len = timing.buffer_len().next_power_of_two().max(4);
        let spectrum = RealPowerSpectrum::new(fft_len);
        let bins = spectrum.bins();
        let bank = FilterBank::new(cfg, sample_rate, fft_len);
        let band_end = bank
            .bands
            .iter()
            .map(|b| b.first_bin + b.weights.len())
            .max()
            .unwrap_or(0);
        let energy_end = bank
            .energy_weights
            .iter()
            .rposition(|&w| w != 0.0)
            .map_or(0, |k| k + 1);
        Self {
            windows: WindowCache::new(&timing),
            spectrum,
            power: vec![0.0; bins],
            used_bins: band_end.max(energy_end).clamp(1, bins),
            bank,
            log_mel: vec![0.0; cfg.mel_bands],
            cepstra: cepstral_matrix(cfg),
            floor: cfg.power_floor,
            remove_dc: cfg.remove_dc,
        }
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

        let energy = dot(&self.power[..used], &self.bank.energy_weights[..used]);
        for (log_mel, band) in self.log_mel.iter_mut().zip(&self.bank.bands) {
            let sum = dot(&self.power[band.first_bin..], &band.weights);
            *log_mel = safe_log(sum * inverse_power, self.floor);
        }

        let mut raw = [0.0f32; RAW_DIMS];
        raw[0] = safe_log(energy * inverse_power, self.floor);
        let bands = self.log_mel.len();
        for (c, row) in raw[1..].iter_mut().zip(self.cepstra.chunks_exact(bands)) {
            *c = dot(&self.log_mel, row);
        }
        raw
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
