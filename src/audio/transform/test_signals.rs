//! Measurements the transforms' unit tests share: they check what a listener would hear (the
//! pitch of a tone, how far an output strays from its input), not how the code gets there.

use std::f64::consts::PI;

/// A unit sine of `freq` Hz, `len` samples at `rate` Hz.
pub fn tone(freq: f64, rate: f64, len: usize) -> Vec<f32> {
    (0..len)
        .map(|i| (2.0 * PI * freq * i as f64 / rate).sin() as f32)
        .collect()
}

/// Frequency from the mean spacing of upward zero crossings: exact enough for one tone, and
/// independent of the FFT code under test elsewhere.
pub fn zero_crossing_frequency(x: &[f32], rate: f64) -> f64 {
    let ups: Vec<usize> = (1..x.len())
        .filter(|&i| x[i - 1] < 0.0 && x[i] >= 0.0)
        .collect();
    rate * (ups.len() - 1) as f64 / (ups[ups.len() - 1] - ups[0]) as f64
}

/// The largest sample-wise difference between two signals (over the shorter length).
pub fn max_abs_difference(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
