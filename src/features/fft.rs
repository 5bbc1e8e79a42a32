//! Power spectrum of a real frame through a half-length complex FFT.
//!
//! The complex FFT is a Stockham radix-4 (with one radix-2 stage when the length is an odd power
//! of two) on separate real and imaginary arrays, written on [`Lanes`] so that four butterflies
//! run at once (SSE natively, `simd128` in wasm). The order of operations is fixed and never
//! fused, and the twiddles come from `libm`, so native and wasm builds give the same bits.

use crate::kernels::Lanes;

/// One pass of the Stockham FFT: `radix`-point butterflies on elements `q = n / radix` apart,
/// the outputs of a butterfly `span` apart.
struct Stage {
    radix: usize,
    span: usize,
    /// Twiddle `w^(r k)`, `w = exp(-2 pi i / (radix span))`, `k = j % span`, at `(r - 1) q + j`.
    twiddle_re: Vec<f32>,
    twiddle_im: Vec<f32>,
}

/// Computes `|X[k]|^2`, `k = 0 ..= n/2`, of a real frame of power-of-two length `n`.
pub struct RealPowerSpectrum {
    len: usize,
    stages: Vec<Stage>,
    /// Ping-pong buffers of the complex FFT (real, imaginary; then the other pair).
    buffers: [Vec<f32>; 4],
    split_twiddles: Vec<(f32, f32)>,
}

impl RealPowerSpectrum {
    /// A transform for frames of `len` samples; `len` must be a power of two, at least 4.
    pub fn new(len: usize) -> Self {
        debug_assert!(len.is_power_of_two() && len >= 4);
        let half = len / 2;
        let mut stages = Vec::new();
        let mut span = 1;
        // Radix-4 passes, then one radix-2 pass when `half` is an odd power of two.
        while span * 4 <= half {
            stages.push(Stage::new(half, 4, span));
            span *= 4;
        }
        if span < half {
            stages.push(Stage::new(half, 2, span));
        }
        let split_twiddles = (0..half)
            .map(|k| {
                let angle = -2.0 * core::f64::consts::PI * k as f64 / len as f64;
                (libm::cos(angle) as f32, libm::sin(angle) as f32)
            })
            .collect();
        Self {
            len,
            stages,
            buffers: core::array::from_fn(|_| vec![0.0; half]),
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
        // The real frame as `half` complex values: even samples real, odd samples imaginary.
        let [re, im, re2, im2] = &mut self.buffers;
        for ((r, i), pair) in re.iter_mut().zip(im.iter_mut()).zip(frame.chunks_exact(2)) {
            *r = pair[0];
            *i = pair[1];
        }
        let mut in_first = true;
        for stage in &self.stages {
            if in_first {
                stage.run(re, im, re2, im2);
            } else {
                stage.run(re2, im2, re, im);
            }
            in_first = !in_first;
        }
        let (re, im) = if in_first {
            (&*re, &*im)
        } else {
            (&*re2, &*im2)
        };

        // Split the half-length transform Z into the real frame's X:
        // X[k] = (Z[k] + conj Z[h-k]) / 2 + w^k (Z[k] - conj Z[h-k]) / 2i.
        power[0] = square(re[0] + im[0]);
        if bins > half {
            power[half] = square(re[0] - im[0]);
        }
        for (k, out) in power.iter_mut().enumerate().take(half.min(bins)).skip(1) {
            let (a_re, a_im) = (re[k], im[k]);
            let (b_re, b_im) = (re[half - k], -im[half - k]);
            let (even_re, even_im) = ((a_re + b_re) * 0.5, (a_im + b_im) * 0.5);
            // (a - b) / 2i = (im, -re) / 2 of (a - b).
            let (odd_re, odd_im) = ((a_im - b_im) * 0.5, (b_re - a_re) * 0.5);
            let (w_re, w_im) = self.split_twiddles[k];
            let x_re = even_re + (w_re * odd_re - w_im * odd_im);
            let x_im = even_im + (w_re * odd_im + w_im * odd_re);
            *out = x_re * x_re + x_im * x_im;
        }
    }
}

impl Stage {
    fn new(n: usize, radix: usize, span: usize) -> Self {
        let q = n / radix;
        let mut twiddle_re = Vec::with_capacity((radix - 1) * q);
        let mut twiddle_im = Vec::with_capacity((radix - 1) * q);
        for r in 1..radix {
            for j in 0..q {
                let k = j % span;
                let angle = -2.0 * core::f64::consts::PI * (r * k) as f64 / (radix * span) as f64;
                twiddle_re.push(libm::cos(angle) as f32);
                twiddle_im.push(libm::sin(angle) as f32);
            }
        }
        Self {
            radix,
            span,
            twiddle_re,
            twiddle_im,
        }
    }

    /// One pass from (`re`, `im`) into (`out_re`, `out_im`), four butterflies at a time.
    fn run(&self, re: &[f32], im: &[f32], out_re: &mut [f32], out_im: &mut [f32]) {
        let q = re.len() / self.radix;
        match (self.radix, self.span) {
            (4, 1) if q % 4 == 0 => self.radix4_first(re, im, out_re, out_im),
            (4, span) if span % 4 == 0 => self.radix4(re, im, out_re, out_im),
            _ => self.any(re, im, out_re, out_im),
        }
    }

    /// The first radix-4 pass: all twiddles are 1, and butterfly `j` writes `4j .. 4j + 4`.
    fn radix4_first(&self, re: &[f32], im: &[f32], out_re: &mut [f32], out_im: &mut [f32]) {
        let q = re.len() / 4;
        for j in (0..q).step_by(4) {
            let v_re = [0, 1, 2, 3].map(|r| Lanes::load(&re[j + r * q..]));
            let v_im = [0, 1, 2, 3].map(|r| Lanes::load(&im[j + r * q..]));
            let (y_re, y_im) = butterfly4(v_re, v_im);
            // Lane l of y[r] goes to 4 (j + l) + r: a 4 x 4 transpose.
            let (y_re, y_im) = (Lanes::transpose(y_re), Lanes::transpose(y_im));
            for l in 0..4 {
                y_re[l].store(&mut out_re[4 * (j + l)..]);
                y_im[l].store(&mut out_im[4 * (j + l)..]);
            }
        }
    }

    /// A radix-4 pass whose span is a multiple of 4: four consecutive butterflies share
    /// `j / span`, so their inputs and outputs are adjacent.
    fn radix4(&self, re: &[f32], im: &[f32], out_re: &mut [f32], out_im: &mut [f32]) {
        let q = re.len() / 4;
        let span = self.span;
        for j in (0..q).step_by(4) {
            let mut v_re = [0, 1, 2, 3].map(|r| Lanes::load(&re[j + r * q..]));
            let mut v_im = [0, 1, 2, 3].map(|r| Lanes::load(&im[j + r * q..]));
            for r in 1..4 {
                let at = (r - 1) * q + j;
                let w_re = Lanes::load(&self.twiddle_re[at..]);
                let w_im = Lanes::load(&self.twiddle_im[at..]);
                (v_re[r], v_im[r]) = complex_mul(v_re[r], v_im[r], w_re, w_im);
            }
            let (y_re, y_im) = butterfly4(v_re, v_im);
            let base = (j / span) * span * 4 + j % span;
            for r in 0..4 {
                y_re[r].store(&mut out_re[base + r * span..]);
                y_im[r].store(&mut out_im[base + r * span..]);
            }
        }
    }

    /// Any pass (radix 2, short transforms), lane by lane where outputs are not adjacent.
    fn any(&self, re: &[f32], im: &[f32], out_re: &mut [f32], out_im: &mut [f32]) {
        let n = re.len();
        let q = n / self.radix;
        let mut j = 0;
        while j < q {
            // Lanes past `q` (only when q < 4) read zeros and are not stored.
            let lanes = (q - j).min(4);
            let load = |values: &[f32], at: usize| -> Lanes {
                if lanes == 4 {
                    Lanes::load(&values[at..at + 4])
                } else {
                    Lanes::new(core::array::from_fn(|l| {
                        if l < lanes {
                            values[at + l]
                        } else {
                            0.0
                        }
                    }))
                }
            };
            let mut v_re = [Lanes::splat(0.0); 4];
            let mut v_im = [Lanes::splat(0.0); 4];
            for r in 0..self.radix {
                let (x_re, x_im) = (load(re, j + r * q), load(im, j + r * q));
                if r == 0 {
                    (v_re[0], v_im[0]) = (x_re, x_im);
                } else {
                    let at = (r - 1) * q + j;
                    let (w_re, w_im) = (load(&self.twiddle_re, at), load(&self.twiddle_im, at));
                    (v_re[r], v_im[r]) = complex_mul(x_re, x_im, w_re, w_im);
                }
            }
            let (y_re, y_im) = if self.radix == 4 {
                butterfly4(v_re, v_im)
            } else {
                let y_re = [v_re[0] + v_re[1], v_re[0] - v_re[1], v_re[2], v_re[3]];
                let y_im = [v_im[0] + v_im[1], v_im[0] - v_im[1], v_im[2], v_im[3]];
                (y_re, y_im)
            };
            let span = self.span;
            if span % 4 == 0 && lanes == 4 {
                // Four consecutive butterflies share j / span: their outputs are adjacent.
                let base = (j / span) * span * self.radix + j % span;
                for r in 0..self.radix {
                    y_re[r].store(&mut out_re[base + r * span..]);
                    y_im[r].store(&mut out_im[base + r * span..]);
                }
            } else {
                for r in 0..self.radix {
                    let (yr, yi) = (y_re[r].to_array(), y_im[r].to_array());
                    for l in 0..lanes {
                        let jl = j + l;
                        let at = (jl / span) * span * self.radix + jl % span + r * span;
                        out_re[at] = yr[l];
                        out_im[at] = yi[l];
                    }
                }
            }
            j += 4;
        }
    }
}

/// `(x_re + i x_im) (w_re + i w_im)`, lane by lane.
#[inline(always)]
fn complex_mul(x_re: Lanes, x_im: Lanes, w_re: Lanes, w_im: Lanes) -> (Lanes, Lanes) {
    (x_re * w_re - x_im * w_im, x_re * w_im + x_im * w_re)
}

/// The forward 4-point DFT of `v`, as real and imaginary lanes.
#[inline(always)]
fn butterfly4(v_re: [Lanes; 4], v_im: [Lanes; 4]) -> ([Lanes; 4], [Lanes; 4]) {
    let (a0_re, a0_im) = (v_re[0] + v_re[2], v_im[0] + v_im[2]);
    let (a1_re, a1_im) = (v_re[0] - v_re[2], v_im[0] - v_im[2]);
    let (a2_re, a2_im) = (v_re[1] + v_re[3], v_im[1] + v_im[3]);
    // d = v1 - v3; the odd outputs take a1 -/+ i d.
    let (d_re, d_im) = (v_re[1] - v_re[3], v_im[1] - v_im[3]);
    (
        [a0_re + a2_re, a1_re + d_im, a0_re - a2_re, a1_re - d_im],
        [a0_im + a2_im, a1_im - d_re, a0_im - a2_im, a1_im + d_re],
    )
}

fn square(x: f32) -> f32 {
    x * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_direct_dft() {
        for n in [4, 8, 16, 32, 64, 128, 512, 2048, 4096] {
            check_against_direct_dft(n);
        }
    }

    #[test]
    fn matches_rustfft() {
        use rustfft::{num_complex::Complex32, FftPlanner};
        for n in [256usize, 2048, 4096] {
            let frame: Vec<f32> = (0..n)
                .map(|i| libm::sinf(i as f32 * 0.011 * (1.0 + i as f32 / n as f32)) * 0.8 + 0.05)
                .collect();
            let mut reference: Vec<Complex32> =
                frame.iter().map(|&x| Complex32::new(x, 0.0)).collect();
            FftPlanner::new()
                .plan_fft_forward(n)
                .process(&mut reference);
            let mut spectrum = RealPowerSpectrum::new(n);
            let bins = spectrum.bins();
            let mut power = vec![0.0; bins];
            spectrum.compute_bins(&frame, &mut power, bins);
            let peak = reference
                .iter()
                .map(|z| z.norm_sqr())
                .fold(0.0f32, f32::max);
            for (k, (&p, z)) in power.iter().zip(&reference).enumerate() {
                let expected = z.norm_sqr();
                assert!(
                    (p - expected).abs() <= 1e-5 * peak + 1e-4 * expected,
                    "n = {n}, bin {k}: {p} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn fewer_bins_leave_the_computed_ones_unchanged() {
        let frame: Vec<f32> = (0..512).map(|i| libm::cosf(i as f32 * 0.3)).collect();
        let mut spectrum = RealPowerSpectrum::new(512);
        let mut all = vec![0.0; spectrum.bins()];
        let bins = spectrum.bins();
        spectrum.compute_bins(&frame, &mut all, bins);
        let mut some = vec![-1.0; spectrum.bins()];
        spectrum.compute_bins(&frame, &mut some, 100);
        assert_eq!(&some[..100], &all[..100]);
        assert!(some[100..].iter().all(|&p| p == -1.0));
    }

    fn check_against_direct_dft(n: usize) {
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
                (f64::from(p) - expected).abs() <= 2e-4 * (1.0 + expected),
                "n = {n}, bin {k}: {p} vs {expected}"
            );
        }
    }
}
