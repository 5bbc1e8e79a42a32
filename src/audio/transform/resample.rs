//! Speed change by band-limited resampling (Hann-windowed sinc interpolation).

use std::f64::consts::PI;

/// Zero crossings of the sinc on each side of the interpolation point.
const ZERO_CROSSINGS: f64 = 16.0;

/// Plays `samples` `factor` times faster at the same sample rate: the output has
/// `round(len / factor)` samples, and every frequency (pitch and formants) is multiplied by
/// `factor`. Output sample `m` is the input at time `m * factor`, interpolated by a windowed
/// sinc whose cut-off is lowered to the output Nyquist frequency when speeding up (no aliasing).
pub fn change_speed(samples: &[f32], factor: f64) -> Vec<f32> {
    if samples.is_empty() || !(factor.is_finite() && factor > 0.0) {
        return samples.to_vec();
    }
    let cutoff = (1.0 / factor).min(1.0);
    let half_width = ZERO_CROSSINGS / cutoff;
    let last = samples.len() - 1;
    let out_len = (samples.len() as f64 / factor).round() as usize;
    (0..out_len)
        .map(|m| {
            let t = m as f64 * factor;
            let lo = (t - half_width).ceil().max(0.0) as usize;
            let hi = ((t + half_width).floor() as usize).min(last);
            let mut acc = 0.0;
            for (k, &x) in samples.iter().enumerate().take(hi + 1).skip(lo) {
                acc += f64::from(x) * kernel(t - k as f64, cutoff, half_width);
            }
            acc as f32
        })
        .collect()
}

fn kernel(d: f64, cutoff: f64, half_width: f64) -> f64 {
    if d.abs() >= half_width {
        return 0.0;
    }
    let x = PI * cutoff * d;
    let sinc = if x.abs() < 1e-12 { 1.0 } else { x.sin() / x };
    cutoff * sinc * 0.5 * (1.0 + (PI * d / half_width).cos())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::transform::test_signals::{
        max_abs_difference, tone, zero_crossing_frequency,
    };

    #[test]
    fn speeding_up_raises_the_frequency_and_shortens_the_signal() {
        let x = tone(440.0, 16_000.0, 16_000);
        for factor in [0.8, 1.0, 1.18] {
            let y = change_speed(&x, factor);
            assert_eq!(y.len(), (16_000.0 / factor).round() as usize);
            let f = zero_crossing_frequency(&y[200..y.len() - 200], 16_000.0);
            assert!((f / 440.0 - factor).abs() < 0.002, "{factor}: {f}");
        }
    }

    #[test]
    fn factor_one_reproduces_the_input() {
        let x = tone(1000.0, 16_000.0, 4000);
        let y = change_speed(&x, 1.0);
        let worst = max_abs_difference(&x, &y);
        assert!(worst < 1e-5, "{worst}");
    }

    #[test]
    fn speeding_up_does_not_alias() {
        // 7 kHz played 1.25x faster would be 8.75 kHz, above Nyquist: it must vanish.
        let x = tone(7000.0, 16_000.0, 16_000);
        let y = change_speed(&x, 1.25);
        let rms = (y[500..y.len() - 500].iter().map(|v| v * v).sum::<f32>()
            / (y.len() - 1000) as f32)
            .sqrt();
        assert!(rms < 0.05, "{rms}");
    }
}
