//! Mel filter bank, band energy weights and the cepstral transform.
//!
//! Everything is defined in physical frequency (Hz), not in FFT bins: triangles are evaluated at
//! each bin's frequency, the pre-emphasis gain is that of the 16 kHz filter at that frequency, and
//! powers are scaled to mean-square units. So a sound gives (nearly) the same band energies at
//! every sample rate; only the density of the bins that sample the triangles differs.

use super::config::{FrontEndConfig, PRE_EMPHASIS_REFERENCE_HZ};
use super::vtln::warp_hz;

/// HTK mel scale.
pub fn hz_to_mel(hz: f64) -> f64 {
    2595.0 * libm::log10(1.0 + hz / 700.0)
}

/// Inverse of [`hz_to_mel`].
pub fn mel_to_hz(mel: f64) -> f64 {
    700.0 * (libm::pow(10.0, mel / 2595.0) - 1.0)
}

/// One triangular filter over a contiguous run of bins.
#[derive(Clone, Debug)]
pub struct Band {
    /// First bin with a non-zero weight.
    pub first_bin: usize,
    /// Weights of bins `first_bin ..`, including pre-emphasis gain and power scaling.
    pub weights: Vec<f32>,
}

/// Bin weights for one rate and FFT length.
#[derive(Clone, Debug)]
pub struct FilterBank {
    /// The mel bands, lowest first.
    pub bands: Vec<Band>,
    /// Weights that turn `|X[k]|^2` into the mean-square power of the signal below the upper
    /// band edge (one-sided bins count twice, DC and a bin exactly at the edge once).
    pub energy_weights: Vec<f32>,
}

impl FilterBank {
    /// Builds the bank for `sample_rate` and an FFT of `fft_len` points. The weights still have
    /// to be divided by the window's sum of squares, which the analyser does per frame.
    pub fn new(cfg: &FrontEndConfig, sample_rate: u32, fft_len: usize) -> Self {
        Self::warped(cfg, sample_rate, fft_len, 1.0)
    }

    /// [`new`](Self::new) with the frequency axis warped by `alpha` in front of the triangles
    /// and the pre-emphasis gain ([`warp_hz`], vocal-tract-length normalisation); the energy
    /// weights do not depend on the warp. `alpha = 1` gives exactly the weights of `new`.
    pub fn warped(cfg: &FrontEndConfig, sample_rate: u32, fft_len: usize, alpha: f32) -> Self {
        let alpha = f64::from(alpha);
        let rate = f64::from(sample_rate);
        let bins = fft_len / 2 + 1;
        let high = f64::from(cfg.effective_mel_high_hz(sample_rate));
        let low = f64::from(cfg.mel_low_hz);
        // Parseval: sum over all n bins of |X|^2 = n * sum (w x)^2, so this scale, divided by
        // sum w^2, gives the window-weighted mean square, independent of rate and window length.
        let scale = 1.0 / fft_len as f64;
        let bin_hz = |k: usize| k as f64 * rate / fft_len as f64;

        let a = f64::from(cfg.pre_emphasis);
        let pre_emphasis_gain = |f: f64| {
            let w = 2.0 * core::f64::consts::PI * f / PRE_EMPHASIS_REFERENCE_HZ;
            1.0 + a * a - 2.0 * a * libm::cos(w)
        };

        let (mel_low, mel_high) = (hz_to_mel(low), hz_to_mel(high));
        let edges: Vec<f64> = (0..cfg.mel_bands + 2)
            .map(|i| {
                mel_to_hz(mel_low + (mel_high - mel_low) * i as f64 / (cfg.mel_bands + 1) as f64)
            })
            .collect();

        let bands = edges
            .windows(3)
            .map(|e| {
                let (left, centre, right) = (e[0], e[1], e[2]);
                let mut first_bin = None;
                let mut weights = Vec::new();
                for k in 0..bins {
                    let f = warp_hz(bin_hz(k), alpha, high);
                    let rising = (f - left) / (centre - left);
                    let falling = (right - f) / (right - centre);
                    let tri = rising.min(falling);
                    if tri > 0.0 {
                        first_bin.get_or_insert(k);
                        weights.push((tri * pre_emphasis_gain(f) * scale) as f32);
                    } else if first_bin.is_some() {
                        break;
                    }
                }
                Band {
                    first_bin: first_bin.unwrap_or(0),
                    weights,
                }
            })
            .collect();

        let energy_weights = (0..bins)
            .map(|k| {
                let f = bin_hz(k);
                let sides = if f > high {
                    0.0
                } else if k == 0 || f == high {
                    1.0
                } else {
                    2.0
                };
                (sides * scale) as f32
            })
            .collect();

        Self {
            bands,
            energy_weights,
        }
    }
}

/// DCT-II (orthonormal) rows 1..=12 with the lifter folded in, as a 12 x bands matrix.
pub fn cepstral_matrix(cfg: &FrontEndConfig) -> Vec<f32> {
    let bands = cfg.mel_bands;
    let lifter = f64::from(cfg.lifter);
    let mut matrix = Vec::with_capacity(12 * bands);
    for n in 1..=12usize {
        let lift = if lifter > 0.0 {
            1.0 + lifter / 2.0 * libm::sin(core::f64::consts::PI * n as f64 / lifter)
        } else {
            1.0
        };
        let norm = libm::sqrt(2.0 / bands as f64);
        for m in 0..bands {
            let angle = core::f64::consts::PI * n as f64 * (m as f64 + 0.5) / bands as f64;
            matrix.push((norm * libm::cos(angle) * lift) as f32);
        }
    }
    matrix
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mel_scale_round_trips() {
        for hz in [0.0, 100.0, 1000.0, 8000.0] {
            assert!((mel_to_hz(hz_to_mel(hz)) - hz).abs() < 1e-6);
        }
        assert!((hz_to_mel(1000.0) - 999.985).abs() < 0.01);
    }

    #[test]
    fn bands_cover_the_range_and_stop_at_nyquist() {
        let cfg = FrontEndConfig::default();
        let bank = FilterBank::new(&cfg, 8_000, 256);
        assert_eq!(bank.bands.len(), cfg.mel_bands);
        assert!(bank.bands.iter().all(|b| !b.weights.is_empty()));
        let last = bank.bands.last().map(|b| b.first_bin + b.weights.len());
        assert!(last.is_some_and(|end| end <= 129));
        // Energy counts bins up to 4 kHz only, the Nyquist bin once.
        assert_eq!(bank.energy_weights[128], bank.energy_weights[0]);
    }
}
