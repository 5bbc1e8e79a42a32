//! Additive noise at a given signal-to-noise ratio, babble, and level changes.

use rand::Rng;

/// Mean square of `samples` (0 for none).
pub fn mean_power(samples: &[f32]) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    samples
        .iter()
        .map(|&s| f64::from(s) * f64::from(s))
        .sum::<f64>()
        / samples.len() as f64
}

/// Signal-to-noise ratio in dB of `signal` against `noise` (mean squares over their lengths).
pub fn snr_db(signal: &[f32], noise: &[f32]) -> f64 {
    10.0 * (mean_power(signal) / mean_power(noise)).log10()
}

/// `len` samples of zero-mean, unit-variance Gaussian noise (Box-Muller on `rng`).
pub fn gaussian_noise(len: usize, rng: &mut impl Rng) -> Vec<f32> {
    let mut out = Vec::with_capacity(len + 1);
    while out.len() < len {
        // 1 - u keeps the logarithm finite (u is in [0, 1)).
        let u: f64 = 1.0 - rng.gen::<f64>();
        let v: f64 = rng.gen::<f64>();
        let radius = (-2.0 * u.ln()).sqrt();
        let angle = std::f64::consts::TAU * v;
        out.push((radius * angle.cos()) as f32);
        out.push((radius * angle.sin()) as f32);
    }
    out.truncate(len);
    out
}

/// Several talkers at once: each is scaled to unit mean square, repeated (or cut) to `len`
/// samples and summed. Talkers that are silent throughout are skipped.
pub fn babble(talkers: &[&[f32]], len: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; len];
    for talker in talkers {
        let power = mean_power(talker);
        if power <= 0.0 || talker.is_empty() {
            continue;
        }
        let scale = (1.0 / power.sqrt()) as f32;
        for (o, &s) in out.iter_mut().zip(talker.iter().cycle()) {
            *o += s * scale;
        }
    }
    out
}

/// `signal + g * noise` with `g` chosen so that the signal-to-noise ratio over the whole clip is
/// `snr_db` (mean squares; the noise is repeated or cut to the signal's length). A silent
/// signal or noise leaves the signal unchanged.
pub fn mix_at_snr(signal: &[f32], noise: &[f32], snr_db: f64) -> Vec<f32> {
    let ps = mean_power(signal);
    let fitted: Vec<f32> = noise.iter().cycle().take(signal.len()).copied().collect();
    let pn = mean_power(&fitted);
    if ps <= 0.0 || pn <= 0.0 || noise.is_empty() {
        return signal.to_vec();
    }
    let gain = (ps / (pn * 10f64.powf(snr_db / 10.0))).sqrt() as f32;
    signal
        .iter()
        .zip(&fitted)
        .map(|(&s, &n)| s + gain * n)
        .collect()
}

/// Every sample multiplied by `10^(db / 20)` (no clipping: the front end reads floats).
pub fn apply_gain_db(samples: &[f32], db: f64) -> Vec<f32> {
    let g = 10f64.powf(db / 20.0) as f32;
    samples.iter().map(|&s| s * g).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    fn tone(len: usize) -> Vec<f32> {
        (0..len).map(|i| 0.3 * (i as f32 * 0.05).sin()).collect()
    }

    #[test]
    fn noise_hits_the_requested_snr() {
        let signal = tone(48_000);
        let noise = gaussian_noise(48_000, &mut Pcg64::seed_from_u64(1));
        for target in [20.0, 10.0, 5.0] {
            let mixed = mix_at_snr(&signal, &noise, target);
            let added: Vec<f32> = mixed.iter().zip(&signal).map(|(m, s)| m - s).collect();
            assert!((snr_db(&signal, &added) - target).abs() < 1e-3, "{target}");
        }
    }

    #[test]
    fn gaussian_noise_has_unit_variance_and_is_reproducible() {
        let a = gaussian_noise(100_000, &mut Pcg64::seed_from_u64(9));
        let b = gaussian_noise(100_000, &mut Pcg64::seed_from_u64(9));
        let c = gaussian_noise(100_000, &mut Pcg64::seed_from_u64(10));
        assert_eq!(a, b);
        assert_ne!(a, c);
        let mean = a.iter().map(|&v| f64::from(v)).sum::<f64>() / a.len() as f64;
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((mean_power(&a) - 1.0).abs() < 0.02);
    }

    #[test]
    fn babble_weighs_talkers_equally() {
        let loud: Vec<f32> = tone(1000).iter().map(|v| v * 10.0).collect();
        let quiet = tone(500);
        let b = babble(&[&loud, &quiet], 1000);
        assert_eq!(b.len(), 1000);
        assert!((mean_power(&babble(&[&loud], 1000)) - 1.0).abs() < 1e-3);
        assert!(mean_power(&b) > 1.0);
    }

    #[test]
    fn gain_moves_the_level_by_its_decibels() {
        let s = tone(1000);
        let q = apply_gain_db(&s, -20.0);
        let change = 10.0 * (mean_power(&q) / mean_power(&s)).log10();
        assert!((change + 20.0).abs() < 1e-3);
    }
}
