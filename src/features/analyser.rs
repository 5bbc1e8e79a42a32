//! One window of samples to one raw frame `[log_energy, c1..c12]`.
//!
//! Batch and streaming both call [`FrameAnalyser::analyse`] on the same window contents, which is
//! what makes their outputs bit-identical.

use super::config::FrontEndConfig;
use super::fft::RealPowerSpectrum;
use super::filterbank::{cepstral_matrix, FilterBank};
use super::timing::FrameTiming;
use super::{RawFrame, RAW_DIMS};

/// Reusable state for analysing frames at one sample rate; allocates only in `new`.
pub struct FrameAnalyser {
    window: Vec<f32>,
    spectrum: RealPowerSpectrum,
    frame: Vec<f32>,
    power: Vec<f32>,
    bank: FilterBank,
    log_mel: Vec<f32>,
    cepstra: Vec<f32>,
    floor: f32,
    window_sum: f32,
}

impl FrameAnalyser {
    /// An analyser for `sample_rate`; the configuration must already be validated.
    pub fn new(sample_rate: u32, cfg: &FrontEndConfig) -> Self {
        let window_len = FrameTiming::new(sample_rate, cfg).window_len();
        let fft_len = window_len.next_power_of_two().max(4);
        let window: Vec<f32> = (0..window_len)
            .map(|n| {
                let phase = 2.0 * core::f64::consts::PI * n as f64 / (window_len - 1) as f64;
                (0.54 - 0.46 * libm::cos(phase)) as f32
            })
            .collect();
        let window_power: f64 = window.iter().map(|&w| f64::from(w) * f64::from(w)).sum();
        let window_sum = window.iter().sum::<f32>().max(f32::MIN_POSITIVE);
        let spectrum = RealPowerSpectrum::new(fft_len);
        let bins = spectrum.bins();
        Self {
            window,
            spectrum,
            frame: vec![0.0; fft_len],
            power: vec![0.0; bins],
            bank: FilterBank::new(cfg, sample_rate, fft_len, window_power),
            log_mel: vec![0.0; cfg.mel_bands],
            cepstra: cepstral_matrix(cfg),
            floor: cfg.power_floor,
            window_sum,
        }
    }

    /// Window length in samples.
    pub fn window_len(&self) -> usize {
        self.window.len()
    }

    /// FFT length in samples.
    pub fn fft_len(&self) -> usize {
        self.spectrum.len()
    }

    /// Analyses one window of raw (not pre-emphasised) samples, `window_len()` long.
    pub fn analyse(&mut self, samples: &[f32]) -> RawFrame {
        // The window-weighted mean is removed first, so the windowed frame has no DC: a DC
        // offset (cheap converters, some microphones) would otherwise count as energy in every
        // frame, and pauses would look voiced.
        let mut weighted = 0.0f32;
        for (&x, &w) in samples.iter().zip(&self.window) {
            weighted += x * w;
        }
        let mean = weighted / self.window_sum;
        for ((dst, &x), &w) in self.frame.iter_mut().zip(samples).zip(&self.window) {
            *dst = (x - mean) * w;
        }
        self.spectrum.compute(&self.frame, &mut self.power);

        let mut energy = 0.0f32;
        for (&p, &w) in self.power.iter().zip(&self.bank.energy_weights) {
            energy += p * w;
        }
        for (log_mel, band) in self.log_mel.iter_mut().zip(&self.bank.bands) {
            let mut sum = 0.0f32;
            for (&p, &w) in self.power[band.first_bin..].iter().zip(&band.weights) {
                sum += p * w;
            }
            *log_mel = safe_log(sum, self.floor);
        }

        let mut raw = [0.0f32; RAW_DIMS];
        raw[0] = safe_log(energy, self.floor);
        let bands = self.log_mel.len();
        for (c, row) in raw[1..].iter_mut().zip(self.cepstra.chunks_exact(bands)) {
            let mut sum = 0.0f32;
            for (&m, &d) in self.log_mel.iter().zip(row) {
                sum += m * d;
            }
            *c = sum;
        }
        raw
    }
}

/// `ln(max(x, floor))`, finite for every input (NaN and overflow included).
fn safe_log(x: f32, floor: f32) -> f32 {
    libm::logf(x.max(floor).min(f32::MAX))
}
