//! Vocal-tract-length perturbation: the spectral envelope warped along the frequency axis.
//!
//! Each 32 ms frame (hop 8 ms, Hann analysis and synthesis windows) is transformed; its
//! envelope is the cepstrally smoothed log magnitude (quefrencies below 3 ms, which leaves out
//! the harmonics of voices up to 330 Hz). Every bin is multiplied by `E(w^-1(f)) / E(f)`, so the
//! formants move to `w(f)` while the harmonics, and with them the pitch, stay where they were.
//! `w` is the piecewise-linear warp of Jaitly and Hinton (2013): `w(f) = alpha f` up to
//! `4800 Hz * min(alpha, 1)` (scaled to the sample rate), then a straight line to Nyquist, so no
//! band is pushed out of the spectrum or left empty.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// Lowest quefrency (seconds) removed from the envelope.
const LIFTER_SECONDS: f64 = 0.003;
/// Largest envelope gain or attenuation applied to one bin (natural log).
const MAX_LOG_GAIN: f64 = 4.0;

/// Moves the formants of `samples` by `alpha` (> 1: a shorter vocal tract, formants up;
/// < 1: a longer one, formants down), keeping pitch, duration and timing.
pub fn warp_formants(samples: &[f32], sample_rate: u32, alpha: f64) -> Vec<f32> {
    if samples.is_empty() || !(alpha.is_finite() && alpha > 0.0) || alpha == 1.0 {
        return samples.to_vec();
    }
    let rate = f64::from(sample_rate);
    let n = ((0.032 * rate) as usize).next_power_of_two().max(64);
    let hop = n / 4;
    let half = n / 2;
    let mut planner = FftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(n);
    let inverse = planner.plan_fft_inverse(n);
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos())
        .collect();
    let lifter = ((LIFTER_SECONDS * rate) as usize).clamp(2, half - 1);
    let source_bin = inverse_warp_bins(alpha, rate, n);

    // Pad by a frame on both sides so every sample is covered by full windows.
    let padded_len = samples.len() + 2 * n;
    let at = |i: usize| -> f64 {
        i.checked_sub(n)
            .and_then(|j| samples.get(j))
            .map_or(0.0, |&s| f64::from(s))
    };
    let mut out = vec![0.0f64; padded_len + n];
    let mut norm = vec![0.0f64; padded_len + n];
    let mut spectrum = vec![Complex::new(0.0, 0.0); n];
    let mut cepstrum = vec![Complex::new(0.0, 0.0); n];
    let mut envelope = vec![0.0f64; half + 1];
    let mut start = 0;
    while start < padded_len {
        for (i, s) in spectrum.iter_mut().enumerate() {
            *s = Complex::new(window[i] * at(start + i), 0.0);
        }
        forward.process(&mut spectrum);
        for (c, s) in cepstrum.iter_mut().zip(&spectrum) {
            *c = Complex::new((s.norm() + 1e-9).ln(), 0.0);
        }
        inverse.process(&mut cepstrum);
        for (q, c) in cepstrum.iter_mut().enumerate() {
            let keep = q < lifter || q > n - lifter;
            *c = if keep {
                *c / n as f64
            } else {
                Complex::new(0.0, 0.0)
            };
        }
        forward.process(&mut cepstrum);
        for (e, c) in envelope.iter_mut().zip(&cepstrum) {
            *e = c.re;
        }
        for k in 0..=half {
            let warped = interpolate(&envelope, source_bin[k]);
            let gain = (warped - envelope[k])
                .clamp(-MAX_LOG_GAIN, MAX_LOG_GAIN)
                .exp();
            spectrum[k] *= gain;
            if k > 0 && k < half {
                spectrum[n - k] = spectrum[k].conj();
            }
        }
        inverse.process(&mut spectrum);
        for i in 0..n {
            out[start + i] += window[i] * spectrum[i].re / n as f64;
            norm[start + i] += window[i] * window[i];
        }
        start += hop;
    }
    (0..samples.len())
        .map(|i| (out[i + n] / norm[i + n].max(1e-9)) as f32)
        .collect()
}

/// For each output bin `0..=n/2`, the (fractional) input bin whose envelope it takes.
fn inverse_warp_bins(alpha: f64, rate: f64, n: usize) -> Vec<f64> {
    let nyquist = rate / 2.0;
    let knee_out = 0.6 * nyquist * alpha.min(1.0);
    let knee_in = knee_out / alpha;
    (0..=n / 2)
        .map(|k| {
            let f_out = k as f64 * rate / n as f64;
            let f_in = if f_out <= knee_out {
                f_out / alpha
            } else {
                nyquist - (nyquist - f_out) * (nyquist - knee_in) / (nyquist - knee_out)
            };
            f_in * n as f64 / rate
        })
        .collect()
}

fn interpolate(values: &[f64], position: f64) -> f64 {
    let last = values.len() - 1;
    let p = position.clamp(0.0, last as f64);
    let i = (p.floor() as usize).min(last - 1);
    let t = p - i as f64;
    values[i] * (1.0 - t) + values[i + 1] * t
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A vowel: a 120 Hz pulse train (voiced) or white noise (whispered, a continuous spectrum
    /// whose formants can be measured without the harmonics' sampling) through two-pole
    /// resonators at `formants`.
    fn vowel(formants: &[f64], rate: f64, len: usize, whispered: bool) -> Vec<f32> {
        use rand::SeedableRng;
        let noise =
            crate::audio::transform::gaussian_noise(len, &mut rand_pcg::Pcg64::seed_from_u64(5));
        let mut x: Vec<f64> = (0..len)
            .map(|i| match whispered {
                true => f64::from(noise[i]),
                false => f64::from(u8::from(i % (rate as usize / 120) == 0)),
            })
            .collect();
        for &f in formants {
            let r = (-PI * 80.0 / rate).exp();
            let (a1, a2) = (-2.0 * r * (2.0 * PI * f / rate).cos(), r * r);
            let (mut y1, mut y2) = (0.0, 0.0);
            for v in x.iter_mut() {
                let y = *v - a1 * y1 - a2 * y2;
                y2 = y1;
                y1 = y;
                *v = y;
            }
        }
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        x.iter().map(|v| (v / peak * 0.5) as f32).collect()
    }

    /// Formant frequencies of `x` by linear prediction (order 14, autocorrelation method over the
    /// whole signal, pre-emphasised), the usual phonetic measurement: the peaks of the LPC
    /// spectrum between 200 and 4000 Hz.
    fn lpc_formants(x: &[f32], rate: f64) -> Vec<f64> {
        let order = 14;
        let e: Vec<f64> = (1..x.len())
            .map(|i| f64::from(x[i]) - 0.97 * f64::from(x[i - 1]))
            .collect();
        let r: Vec<f64> = (0..=order)
            .map(|lag| {
                e[..e.len() - lag]
                    .iter()
                    .zip(&e[lag..])
                    .map(|(a, b)| a * b)
                    .sum()
            })
            .collect();
        // Levinson-Durbin.
        let mut a = vec![0.0; order + 1];
        a[0] = 1.0;
        let mut err = r[0];
        for i in 1..=order {
            let k = -(0..i).map(|j| a[j] * r[i - j]).sum::<f64>() / err;
            let prev = a.clone();
            for j in 1..i {
                a[j] = prev[j] + k * prev[i - j];
            }
            a[i] = k;
            err *= 1.0 - k * k;
        }
        let gain = |hz: f64| {
            let w = 2.0 * PI * hz / rate;
            let (re, im) = a.iter().enumerate().fold((0.0, 0.0), |(re, im), (j, c)| {
                (re + c * (w * j as f64).cos(), im - c * (w * j as f64).sin())
            });
            -(re * re + im * im).ln()
        };
        let spectrum: Vec<f64> = (200..=4000).step_by(5).map(|f| gain(f as f64)).collect();
        (1..spectrum.len() - 1)
            .filter(|&i| spectrum[i] > spectrum[i - 1] && spectrum[i] >= spectrum[i + 1])
            .map(|i| 200.0 + 5.0 * i as f64)
            .collect()
    }

    fn pitch_lag(x: &[f32]) -> usize {
        let ac = |lag: usize| -> f64 {
            x[..x.len() - lag]
                .iter()
                .zip(&x[lag..])
                .map(|(a, b)| f64::from(*a) * f64::from(*b))
                .sum()
        };
        (60..250)
            .max_by(|&a, &b| ac(a).total_cmp(&ac(b)))
            .expect("the test's input is valid")
    }

    #[test]
    fn warping_moves_the_formants_and_keeps_the_pitch() {
        let rate = 16_000.0;
        let whisper = vowel(&[700.0, 1800.0], rate, 32_000, true);
        let voiced = vowel(&[700.0, 1800.0], rate, 32_000, false);
        let before = lpc_formants(&whisper, rate);
        assert!(
            (before[0] - 700.0).abs() < 40.0 && (before[1] - 1800.0).abs() < 50.0,
            "{before:?}"
        );
        for alpha in [0.85, 1.15] {
            let y = warp_formants(&whisper, 16_000, alpha);
            assert_eq!(y.len(), whisper.len());
            let after = lpc_formants(&y, rate);
            for (f, g) in before.iter().zip(&after).take(2) {
                assert!(
                    (g / f - alpha).abs() < 0.04,
                    "{alpha}: {before:?} -> {after:?}"
                );
            }
            let y = warp_formants(&voiced, 16_000, alpha);
            assert_eq!(pitch_lag(&y), pitch_lag(&voiced), "{alpha}");
        }
    }

    #[test]
    fn the_identity_warp_returns_the_input() {
        let x = vowel(&[500.0], 16_000.0, 4000, false);
        assert_eq!(warp_formants(&x, 16_000, 1.0), x);
        // A warp that only rounds: envelope gains of exactly 1 reconstruct the signal.
        let y = warp_formants(&x, 16_000, 1.0 + 1e-12);
        let worst = crate::audio::transform::test_signals::max_abs_difference(&x, &y);
        assert!(worst < 1e-4, "{worst}");
    }

    #[test]
    fn the_warp_maps_nyquist_to_itself() {
        for alpha in [0.8, 1.25] {
            let bins = inverse_warp_bins(alpha, 16_000.0, 512);
            assert!((bins[256] - 256.0).abs() < 1e-9);
            assert!(bins.windows(2).all(|w| w[1] > w[0]));
        }
    }
}
