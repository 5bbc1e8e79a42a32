//! The 27-D expansion: statics plus regression deltas, in the five groups of the paper.
//!
//! Over a window of `2N + 1` frames a least-squares polynomial is fitted per dimension: the
//! delta is the slope of the line fit, `sum n x[n] / sum n^2` (HTK's regression delta), and the
//! delta-delta is the second derivative of the quadratic fit (a Savitzky-Golay filter; for N = 2
//! the weights are `(2, -1, -2, -1, 2) / 7`). Both need only N frames of lookahead, where HTK's
//! delta-of-delta needs 2N. At the edges the first and last frames are repeated.
//!
//! Causal deltas fit the same polynomials to the last `2N + 1` frames, so they describe the
//! trajectory N frames ago, with no lookahead.

use super::config::FrontEndConfig;
use super::{FeatureFrame, RawFrame, FEATURE_DIMS};

/// Regression weights for one delta window; shared by batch and streaming.
#[derive(Clone, Debug)]
pub struct DeltaKernel {
    first: Vec<f32>,
    second: Vec<f32>,
    static_index: usize,
}

impl DeltaKernel {
    /// Weights for `cfg.delta_window` and `cfg.causal_deltas`.
    pub fn new(cfg: &FrontEndConfig) -> Self {
        let half = cfg.delta_window as i64;
        let offsets = || (-half..=half).map(|n| n as f64);
        let s0 = (2 * half + 1) as f64;
        let s2: f64 = offsets().map(|n| n * n).sum();
        let s4: f64 = offsets().map(|n| n * n * n * n).sum();
        let first = offsets().map(|n| (n / s2) as f32).collect();
        let second = offsets()
            .map(|n| (2.0 * (s0 * n * n - s2) / (s0 * s4 - s2 * s2)) as f32)
            .collect();
        let static_index = if cfg.causal_deltas {
            2 * cfg.delta_window
        } else {
            cfg.delta_window
        };
        Self {
            first,
            second,
            static_index,
        }
    }

    /// Frames in the window, `2N + 1`.
    pub fn len(&self) -> usize {
        self.first.len()
    }

    /// Always false: a window has at least three frames.
    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }

    /// Position in the window (oldest first) of the frame whose statics are output.
    pub fn static_index(&self) -> usize {
        self.static_index
    }

    /// The feature frame for a window of `len()` normalised raw frames, oldest first.
    pub fn expand_window(&self, window: &[RawFrame]) -> FeatureFrame {
        let mut delta = [0.0f32; 13];
        let mut delta2 = [0.0f32; 13];
        for ((frame, &a), &b) in window.iter().zip(&self.first).zip(&self.second) {
            for d in 0..13 {
                delta[d] += a * frame[d];
                delta2[d] += b * frame[d];
            }
        }
        let current = &window[self.static_index];
        let mut out = [0.0f32; FEATURE_DIMS];
        out[0] = current[0];
        out[1] = delta[0];
        out[2] = delta2[0];
        out[3..15].copy_from_slice(&current[1..13]);
        out[15..21].copy_from_slice(&delta[1..7]);
        out[21..27].copy_from_slice(&delta2[1..7]);
        out
    }
}

/// Expands mean-normalised raw frames to 27-D feature frames
/// (`E dE ddE | c1..c5 | c6..c12 | dc1..dc6 | ddc1..ddc6`).
pub fn expand(normalised_raw: &[RawFrame], cfg: &FrontEndConfig) -> Vec<FeatureFrame> {
    let kernel = DeltaKernel::new(cfg);
    let n = normalised_raw.len();
    let mut window = vec![[0.0f32; 13]; kernel.len()];
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        for (i, slot) in window.iter_mut().enumerate() {
            let source = (k + i).saturating_sub(kernel.static_index()).min(n - 1);
            *slot = normalised_raw[source];
        }
        out.push(kernel.expand_window(&window));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(n: usize) -> Vec<RawFrame> {
        (0..n)
            .map(|k| {
                let t = k as f32;
                let mut f = [0.0; 13];
                f[0] = 2.0 * t; // linear: delta 2, delta2 0
                f[1] = 0.5 * t * t; // quadratic: delta t, delta2 1
                f
            })
            .collect()
    }

    #[test]
    fn regression_deltas_of_polynomials() {
        let cfg = FrontEndConfig::default();
        let out = expand(&ramp(20), &cfg);
        let f = out[10];
        assert!((f[1] - 2.0).abs() < 1e-5 && f[2].abs() < 1e-5);
        assert!((f[15] - 10.0).abs() < 1e-4 && (f[21] - 1.0).abs() < 1e-4);
        assert_eq!(f[0], 20.0);
        assert_eq!(f[3], 50.0);
    }

    #[test]
    fn causal_deltas_lag_by_the_window() {
        let cfg = FrontEndConfig {
            causal_deltas: true,
            ..FrontEndConfig::default()
        };
        let out = expand(&ramp(20), &cfg);
        let f = out[10];
        assert_eq!(f[0], 20.0);
        // Slope of t^2/2 at frame 8, two frames back.
        assert!((f[15] - 8.0).abs() < 1e-4 && (f[21] - 1.0).abs() < 1e-4);
    }
}
