//! Tempo change without pitch change: WSOLA (waveform-similarity overlap-add, Verhelst and
//! Roelands 1993).

/// Plays `samples` `factor` times faster with pitch and formants kept: the output has
/// `round(len / factor)` samples. Output frames of 20 ms, Hann-windowed, overlap by half; the
/// frame for output time `t` is read near input time `t * factor`, shifted by at most 6 ms to
/// the position whose waveform best continues the previous frame, so periods are not broken.
/// Timing is kept within that 6 ms.
pub fn change_tempo(samples: &[f32], sample_rate: u32, factor: f64) -> Vec<f32> {
    if samples.is_empty() || !(factor.is_finite() && factor > 0.0) {
        return samples.to_vec();
    }
    let frame = ((0.02 * f64::from(sample_rate)) as usize / 2 * 2).max(8);
    let hop = frame / 2;
    let tolerance = (0.006 * f64::from(sample_rate)) as isize;
    // Periodic Hann: frames half a frame apart sum to exactly one.
    let window: Vec<f32> = (0..frame)
        .map(|i| (0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / frame as f64).cos()) as f32)
        .collect();
    let at = |i: isize| -> f32 {
        if i < 0 {
            0.0
        } else {
            samples.get(i as usize).copied().unwrap_or(0.0)
        }
    };
    let out_len = (samples.len() as f64 / factor).round() as usize;
    let mut out = vec![0.0f32; out_len + frame];
    let mut previous: isize = 0;
    let mut k = 0usize;
    while k * hop < out_len {
        let ideal = (k as f64 * hop as f64 * factor).round() as isize;
        let start = if k == 0 {
            0
        } else {
            // The natural continuation of the previous frame, to be matched.
            let natural = previous + hop as isize;
            let mut best = (f64::NEG_INFINITY, ideal);
            // Nearest shifts first, so that ties (silence) keep the ideal timing.
            // 0, 1, -1, 2, -2, ... (the skipped item is the first of the pair 0, -0).
            for delta in (0..=tolerance).flat_map(|d| [d, -d]).skip(1) {
                let candidate = ideal + delta;
                let (mut dot, mut energy) = (0.0f64, 1e-12f64);
                for i in (0..frame as isize).step_by(2) {
                    let c = f64::from(at(candidate + i));
                    dot += c * f64::from(at(natural + i));
                    energy += c * c;
                }
                let score = dot / energy.sqrt();
                if score > best.0 {
                    best = (score, candidate);
                }
            }
            best.1
        };
        let base = k * hop;
        for (i, &w) in window.iter().enumerate() {
            out[base + i] += w * at(start + i as isize);
        }
        previous = start;
        k += 1;
    }
    // The first half frame had only one (rising) window: restore its gain.
    for (o, &w) in out.iter_mut().zip(&window).take(hop) {
        if w > 1e-3 {
            *o /= w;
        }
    }
    out.truncate(out_len);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::transform::test_signals::zero_crossing_frequency;
    use std::f64::consts::PI;

    #[test]
    fn tempo_changes_the_length_and_keeps_the_pitch() {
        let x: Vec<f32> = (0..32_000)
            .map(|i| (2.0 * PI * 150.0 * i as f64 / 16_000.0).sin() as f32 * 0.5)
            .collect();
        for factor in [0.85, 1.15] {
            let y = change_tempo(&x, 16_000, factor);
            assert_eq!(y.len(), (32_000.0 / factor).round() as usize);
            let f = zero_crossing_frequency(&y[400..y.len() - 400], 16_000.0);
            assert!((f - 150.0).abs() < 1.0, "{factor}: {f}");
            // No dips where frames join: the envelope stays flat.
            let rms: Vec<f32> = y[400..y.len() - 400]
                .chunks(320)
                .map(|c| (c.iter().map(|v| v * v).sum::<f32>() / c.len() as f32).sqrt())
                .collect();
            let (lo, hi) = rms
                .iter()
                .fold((f32::MAX, 0.0f32), |a, &r| (a.0.min(r), a.1.max(r)));
            assert!(lo > 0.9 * hi, "{factor}: {lo} {hi}");
        }
    }

    #[test]
    fn events_move_to_their_scaled_times() {
        // A click train, one click every 0.25 s: after the change each click sits at t / factor.
        let mut x = vec![0.0f32; 32_000];
        for c in 1..8 {
            for i in 0..160 {
                x[c * 4000 + i] = (i as f32 * 0.7).sin();
            }
        }
        let factor = 1.15;
        let y = change_tempo(&x, 16_000, factor);
        for c in 1..8 {
            let expected = (c * 4000) as f64 / factor;
            let onset = (0..y.len())
                .find(|&i| i as f64 > expected - 400.0 && y[i].abs() > 0.1)
                .expect("the test's input is valid");
            assert!(
                (onset as f64 - expected).abs() <= 160.0,
                "{c}: {onset} vs {expected}"
            );
        }
    }
}
