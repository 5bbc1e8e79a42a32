//! Biquad filters (the "Audio EQ Cookbook" of R. Bristow-Johnson) for microphone colouring and
//! band limits.

use std::f64::consts::PI;

/// Q of the two sections of a fourth-order Butterworth filter.
const BUTTERWORTH_4: [f64; 2] = [0.541_196_100_146_197, 1.306_562_964_876_376_7];

/// One second-order section, run in transposed direct form II in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    fn normalised(b: [f64; 3], a0: f64, a: [f64; 2]) -> Self {
        Self {
            b: b.map(|v| v / a0),
            a: a.map(|v| v / a0),
        }
    }

    /// Second-order low-pass at `hz` with quality `q`.
    pub fn low_pass(sample_rate: u32, hz: f64, q: f64) -> Self {
        let (cos, alpha) = Self::prewarp(sample_rate, hz, q);
        let b1 = 1.0 - cos;
        Self::normalised(
            [b1 / 2.0, b1, b1 / 2.0],
            1.0 + alpha,
            [-2.0 * cos, 1.0 - alpha],
        )
    }

    /// Second-order high-pass at `hz` with quality `q`.
    pub fn high_pass(sample_rate: u32, hz: f64, q: f64) -> Self {
        let (cos, alpha) = Self::prewarp(sample_rate, hz, q);
        let b1 = 1.0 + cos;
        Self::normalised(
            [b1 / 2.0, -b1, b1 / 2.0],
            1.0 + alpha,
            [-2.0 * cos, 1.0 - alpha],
        )
    }

    /// Peaking equaliser: `gain_db` at `hz`, bandwidth set by `q`, unity far from it.
    pub fn peaking(sample_rate: u32, hz: f64, q: f64, gain_db: f64) -> Self {
        let (cos, alpha) = Self::prewarp(sample_rate, hz, q);
        let a = 10f64.powf(gain_db / 40.0);
        Self::normalised(
            [1.0 + alpha * a, -2.0 * cos, 1.0 - alpha * a],
            1.0 + alpha / a,
            [-2.0 * cos, 1.0 - alpha / a],
        )
    }

    fn prewarp(sample_rate: u32, hz: f64, q: f64) -> (f64, f64) {
        let nyquist = f64::from(sample_rate) / 2.0;
        let w = 2.0 * PI * hz.clamp(1.0, 0.99 * nyquist) / f64::from(sample_rate);
        (w.cos(), w.sin() / (2.0 * q.max(1e-3)))
    }

    /// Filters `samples` from a zero state.
    pub fn apply(&self, samples: &[f32]) -> Vec<f32> {
        let (mut z1, mut z2) = (0.0f64, 0.0f64);
        samples
            .iter()
            .map(|&x| {
                let x = f64::from(x);
                let y = self.b[0] * x + z1;
                z1 = self.b[1] * x - self.a[0] * y + z2;
                z2 = self.b[2] * x - self.a[1] * y;
                y as f32
            })
            .collect()
    }

    /// Magnitude response at `hz`, in dB.
    pub fn response_db(&self, sample_rate: u32, hz: f64) -> f64 {
        let w = 2.0 * PI * hz / f64::from(sample_rate);
        let z1 = (w.cos(), -w.sin());
        let z2 = ((2.0 * w).cos(), -(2.0 * w).sin());
        let num = (
            self.b[0] + self.b[1] * z1.0 + self.b[2] * z2.0,
            self.b[1] * z1.1 + self.b[2] * z2.1,
        );
        let den = (
            1.0 + self.a[0] * z1.0 + self.a[1] * z2.0,
            self.a[0] * z1.1 + self.a[1] * z2.1,
        );
        10.0 * ((num.0 * num.0 + num.1 * num.1) / (den.0 * den.0 + den.1 * den.1)).log10()
    }
}

/// Fourth-order Butterworth high-pass at `low_hz` then low-pass at `high_hz` (either may be
/// `None`): a microphone's or a channel's band limits.
pub fn band_limit(
    samples: &[f32],
    sample_rate: u32,
    low_hz: Option<f64>,
    high_hz: Option<f64>,
) -> Vec<f32> {
    let mut out = samples.to_vec();
    for q in BUTTERWORTH_4 {
        if let Some(hz) = low_hz {
            out = Biquad::high_pass(sample_rate, hz, q).apply(&out);
        }
        if let Some(hz) = high_hz {
            out = Biquad::low_pass(sample_rate, hz, q).apply(&out);
        }
    }
    out
}

/// The telephone band, 300-3400 Hz.
pub fn telephone_band(samples: &[f32], sample_rate: u32) -> Vec<f32> {
    band_limit(samples, sample_rate, Some(300.0), Some(3400.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone_db(hz: f64, filter: impl Fn(&[f32]) -> Vec<f32>) -> f64 {
        let x: Vec<f32> = (0..16_000)
            .map(|i| (2.0 * PI * hz * i as f64 / 16_000.0).sin() as f32)
            .collect();
        let y = filter(&x);
        let p = |v: &[f32]| v[4000..].iter().map(|s| f64::from(*s).powi(2)).sum::<f64>();
        10.0 * (p(&y) / p(&x)).log10()
    }

    #[test]
    fn the_telephone_band_passes_speech_and_cuts_outside() {
        let tel = |x: &[f32]| telephone_band(x, 16_000);
        assert!(tone_db(1000.0, tel).abs() < 0.5);
        assert!(tone_db(300.0, tel) < -2.5 && tone_db(300.0, tel) > -3.5);
        assert!(tone_db(100.0, tel) < -30.0);
        assert!(tone_db(7000.0, tel) < -20.0);
    }

    #[test]
    fn the_peaking_filter_boosts_by_its_gain_at_its_centre() {
        let f = Biquad::peaking(16_000, 1000.0, 1.0, 6.0);
        assert!((f.response_db(16_000, 1000.0) - 6.0).abs() < 1e-9);
        assert!(f.response_db(16_000, 60.0).abs() < 0.2);
        assert!((tone_db(1000.0, |x| f.apply(x)) - 6.0).abs() < 0.1);
    }
}
