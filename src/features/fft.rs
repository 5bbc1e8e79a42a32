//! Power spectrum of a real frame through a half-length complex FFT.
//!
//! rustfft's `Radix4` is constructed directly (never the planner), so no SIMD path is chosen at
//! run time and native and wasm builds execute the same scalar arithmetic. The real-input split
//! step uses twiddles computed with `libm`, which is bit-identical on every target.

use rustfft::num_complex::Complex32;
use rustfft::{algorithm::Radix4, Fft, FftDirection};

/// Computes `|X[k]|^2`, `k = 0 ..= n/2`, of a real frame of power-of-two length `n`.
pub struct RealPowerSpectrum {
    len: usize,
    fft: Radix4<f32>,
    packed: Vec<Complex32>,
    scratch: Vec<Complex32>,
    split_twiddles: Vec<Complex32>,
}

impl RealPowerSpectrum {
    /// A transform for frames of `len` samples; `len` must be a power of two, at least 4.
    pub fn new(len: usize) -> Self {
        debug_assert!(len.is_power_of_two() && len >= 4);
        let half = len / 2;
        let fft = Radix4::new(half, FftDirection::Forward);
        let scratch = vec![Complex32::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        let split_twiddles = (0..half)
            .map(|k| {
                let angle = -2.0 * core::f64::consts::PI * k as f64 / len as f64;
                Complex32::new(libm::cos(angle) as f32, libm::sin(angle) as f32)
            })
            .collect();
        Self {
            len,
            fft,
            packed: vec![Complex32::new(0.0, 0.0); half],
            scratch,
            split_twiddles,
        }
    }

    /// Frame length `n`.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Number of output bins, `n/2 + 1`.
    pub fn bins(&self) -> usize {
        self.len / 2 + 1
    }

    /// Writes the power spectrum of `frame` (length `n`) into `power[..bins]`, `bins <= n/2 + 1`
    /// (a filter bank needs only the bins it covers); the rest of `power` is left as it was.
    /// A bin's value does not depend on `bins`.
    pub fn compute_bins(&mut self, frame: &[f32], power: &mut [f32], bins: usize) {
        let half = self.len / 2;
        for (z, pair) in self.packed.iter_mut().zip(frame.chunks_exact(2)) {
            *z = Complex32::new(pair[0], pair[1]);
        }
        self.fft
            .process_with_scratch(&mut self.packed, &mut self.scratch);

        let z0 = self.packed[0];
        power[0] = square(z0.re + z0.im);
        if bins > half {
            power[half] = square(z0.re - z0.im);
        }
        for (k, out) in power.iter_mut().enumerate().take(half.min(bins)).skip(1) {
            let a = self.packed[k];
            let b = self.packed[half - k].conj();
            let even = (a + b) * 0.5;
            let odd = (a - b) * Complex32::new(0.0, -0.5);
            let x = even + self.split_twiddles[k] * odd;
            *out = x.re * x.re + x.im * x.im;
        }
    }
}

fn square(x: f32) -> f32 {
    x * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_direct_dft() {
        let n = 64;
        let frame: Vec<f32> = (0..n)
            .map(|i| libm::sinf(i as f32 * 0.37) + 0.25 * libm::cosf(i as f32 * 1.9) + 0.1)
            .collect();
        let mut spectrum = RealPowerSpectrum::new(n);
        let mut power = vec![0.0; spectrum.bins()];
        let bins = spectrum.bins();
        spectrum.compute_bins(&frame, &mut power, bins);
        for (k, &p) in power.iter().enumerate() {
            let (mut re, mut im) = (0.0f64, 0.0f64);
            for (i, &x) in frame.iter().enumerate() {
                let angle = -2.0 * std::f64::consts::PI * (k * i) as f64 / n as f64;
                re += f64::from(x) * angle.cos();
                im += f64::from(x) * angle.sin();
            }
            let expected = re * re + im * im;
            assert!(
                (f64::from(p) - expected).abs() <= 1e-4 * (1.0 + expected),
                "bin {k}: {p} vs {expected}"
            );
        }
    }
}
