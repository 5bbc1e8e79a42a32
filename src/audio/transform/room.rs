//! Reverberation through a synthetic room impulse response.
//!
//! The response is Polack's statistical model of a diffuse field: a direct-path impulse, then,
//! after a 5 ms gap (the first reflections), Gaussian noise whose energy decays by 60 dB in
//! `rt60` seconds. The direct-to-reverberant energy ratio sets how far away the talker sounds.
//! It has the two numbers that matter for the features (decay time and distance) without a
//! room's geometry.

use super::noise::gaussian_noise;
use rand::Rng;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// Delay of the reverberant tail behind the direct path, seconds.
const TAIL_DELAY_SECONDS: f64 = 0.005;

/// A room impulse response at `sample_rate`: decay time `rt60` (s, to -60 dB) and
/// direct-to-reverberant ratio `drr_db`. Its length is `rt60`; sample 0 is the direct path (1).
pub fn room_response(sample_rate: u32, rt60: f64, drr_db: f64, rng: &mut impl Rng) -> Vec<f32> {
    let rate = f64::from(sample_rate);
    let len = ((rt60.max(0.01) * rate) as usize).max(2);
    let delay = ((TAIL_DELAY_SECONDS * rate) as usize).min(len - 1).max(1);
    let noise = gaussian_noise(len, rng);
    // Energy falls by 10^-6 (60 dB) in rt60; the amplitude by its square root.
    let energy_decay = -6.0 * std::f64::consts::LN_10 / (rt60.max(0.01) * rate);
    let mut ir: Vec<f64> = (0..len)
        .map(|i| {
            if i < delay {
                0.0
            } else {
                f64::from(noise[i]) * (0.5 * energy_decay * i as f64).exp()
            }
        })
        .collect();
    let tail_energy: f64 = ir.iter().map(|v| v * v).sum();
    let scale = (10f64.powf(-drr_db / 10.0) / tail_energy.max(1e-30)).sqrt();
    ir.iter_mut().for_each(|v| *v *= scale);
    ir[0] = 1.0;
    ir.into_iter().map(|v| v as f32).collect()
}

/// Decay time (s) of an impulse response from its Schroeder backward integral, fitted between
/// -5 and -25 dB and extrapolated to -60 dB (T20).
pub fn schroeder_rt60(ir: &[f32], sample_rate: u32) -> f64 {
    let mut remaining: Vec<f64> = ir.iter().map(|&v| f64::from(v) * f64::from(v)).collect();
    for i in (0..remaining.len().saturating_sub(1)).rev() {
        remaining[i] += remaining[i + 1];
    }
    let total = remaining.first().copied().unwrap_or(0.0).max(1e-30);
    let db: Vec<f64> = remaining
        .iter()
        .map(|&e| 10.0 * (e / total).log10())
        .collect();
    let crossing = |level: f64| db.iter().position(|&d| d <= level).unwrap_or(db.len());
    let (a, b) = (crossing(-5.0), crossing(-25.0));
    3.0 * (b - a) as f64 / f64::from(sample_rate)
}

/// Linear convolution of `samples` with `ir`, cut to the input's length (the tail that rings on
/// after the clip is dropped, so the timing of the clip is kept), by one FFT.
pub fn convolve(samples: &[f32], ir: &[f32]) -> Vec<f32> {
    if samples.is_empty() || ir.is_empty() {
        return samples.to_vec();
    }
    let n = (samples.len() + ir.len() - 1).next_power_of_two();
    let mut planner = FftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(n);
    let spread = |v: &[f32]| -> Vec<Complex<f64>> {
        let mut buf = vec![Complex::new(0.0, 0.0); n];
        for (b, &s) in buf.iter_mut().zip(v) {
            b.re = f64::from(s);
        }
        forward.process(&mut buf);
        buf
    };
    let mut product = spread(samples);
    for (p, h) in product.iter_mut().zip(spread(ir)) {
        *p *= h;
    }
    planner.plan_fft_inverse(n).process(&mut product);
    product[..samples.len()]
        .iter()
        .map(|c| (c.re / n as f64) as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    #[test]
    fn the_response_decays_in_its_rt60_with_its_direct_ratio() {
        for (rt60, drr) in [(0.3, 3.0), (0.8, -3.0)] {
            let ir = room_response(16_000, rt60, drr, &mut Pcg64::seed_from_u64(3));
            // Measured on the tail alone: the direct path is a step in the integral.
            let measured = schroeder_rt60(&ir[1..], 16_000);
            assert!((measured / rt60 - 1.0).abs() < 0.1, "{rt60}: {measured}");
            let tail: f64 = ir[1..].iter().map(|v| f64::from(*v).powi(2)).sum();
            assert!((10.0 * (1.0 / tail).log10() - drr).abs() < 1e-4);
        }
    }

    #[test]
    fn fft_convolution_equals_direct_convolution() {
        let x: Vec<f32> = (0..300).map(|i| ((i * 37) % 11) as f32 - 5.0).collect();
        let h: Vec<f32> = (0..40).map(|i| 1.0 / (1.0 + i as f32)).collect();
        let y = convolve(&x, &h);
        assert_eq!(y.len(), x.len());
        for (i, &v) in y.iter().enumerate() {
            let direct: f32 = (0..=i.min(h.len() - 1)).map(|k| h[k] * x[i - k]).sum();
            assert!((v - direct).abs() < 1e-3, "{i}: {v} vs {direct}");
        }
    }
}
