//! Power spectrum of a real frame through a half-length complex FFT.
//!
//! The complex FFT is a Stockham radix-4 (with one radix-2 stage when the length is an odd power
//! of two) on separate real and imaginary arrays, written on [`Lanes`] so that four butterflies
//! run at once (SSE natively, `simd128` in wasm). The order of operations is fixed and never
//! fused, and the twiddles come from `libm`, so native and wasm builds give the same bits.
//!
//! Frames are shorter than the transform (a 25 ms window is 1,202 samples of a 2,048-point FFT
//! at 48 kHz): the zero padding is never stored, and the first pass skips the butterfly inputs
//! that lie in it. Skipping an addition of zero changes at most the sign of a zero, which no
//! power differs by.

use crate::kernels::Lanes;

/// One pass of the Stockham FFT: `radix`-point butterflies on elements `q = n / radix` apart,
/// the outputs of a butterfly `span` apart.
struct Stage {
    radix: usize,
    span: usize,
    /// Twiddle `w^(r k)`, `w = exp(-2 pi i / (radix span))`, `k = j % span`, at
    /// `(r - 1) span + k`: one row per input but the first, one column per position in a block.
    twiddle_re: Vec<f32>,
    twiddle_im: Vec<f32>,
}

/// Computes `|X[k]|^2`, `k = 0 ..= n/2`, of a real frame of power-of-two length `n`.
pub struct RealPowerSpectrum {
    len: usize,
    stages: Vec<Stage>,
    /// Ping-pong buffers of the complex FFT (real, imaginary; then the other pair).
    buffers: [Vec<f32>; 4],
    /// `w^k = exp(-2 pi i k / n)`, `k < n/2`, real and imaginary parts.
    split_re: Vec<f32>,
    split_im: Vec<f32>,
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
            stages.push(Stage::new(4, span));
            span *= 4;
        }
        if span < half {
            stages.push(Stage::new(2, span));
        }
        let angle = |k: usize| -2.0 * core::f64::consts::PI * k as f64 / len as f64;
        Self {
            len,
            stages,
            buffers: core::array::from_fn(|_| vec![0.0; half]),
            split_re: (0..half).map(|k| libm::cos(angle(k)) as f32).collect(),
            split_im: (0..half).map(|k| libm::sin(angle(k)) as f32).collect(),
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

    /// Writes the power spectrum of `frame` (at most `n` samples, zero-padded to `n`) into
    /// `power[..bins]`, `bins <= n/2 + 1` (a filter bank needs only the bins it covers); the
    /// rest of `power` is left as it was. A bin's value does not depend on `bins`. (The
    /// analyser windows while packing: [`compute_windowed_bins`](Self::compute_windowed_bins).)
    #[cfg(test)]
    pub fn compute_bins(&mut self, frame: &[f32], power: &mut [f32], bins: usize) {
        let frame = &frame[..frame.len().min(self.len)];
        let pairs = frame.chunks_exact(2);
        let last = pairs.remainder().first().copied();
        self.transform(pairs.map(|p| (p[0], p[1])), last, power, bins);
    }

    /// [`compute_bins`](Self::compute_bins) of the frame `(samples[i] - mean) * window[i]`
    /// (over their common length), without storing the windowed frame.
    pub fn compute_windowed_bins(
        &mut self,
        samples: &[f32],
        window: &[f32],
        mean: f32,
        power: &mut [f32],
        bins: usize,
    ) {
        let n = samples.len().min(window.len()).min(self.len);
        let (samples, window) = (samples[..n].chunks_exact(2), window[..n].chunks_exact(2));
        let last = match (samples.remainder(), window.remainder()) {
            ([x], [w]) => Some((x - mean) * w),
            _ => None,
        };
        let pairs = samples
            .zip(window)
            .map(|(x, w)| ((x[0] - mean) * w[0], (x[1] - mean) * w[1]));
        self.transform(pairs, last, power, bins);
    }

    /// The power spectrum of the frame made of `pairs` of samples, then `last` when the
    /// frame's length is odd, zero after.
    fn transform(
        &mut self,
        pairs: impl Iterator<Item = (f32, f32)>,
        last: Option<f32>,
        power: &mut [f32],
        bins: usize,
    ) {
        let half = self.len / 2;
        // The real frame as `half` complex values: even samples real, odd samples imaginary.
        let [re, im, re2, im2] = &mut self.buffers;
        let mut live = 0;
        for ((r, i), (even, odd)) in re.iter_mut().zip(im.iter_mut()).zip(pairs) {
            (*r, *i) = (even, odd);
            live += 1;
        }
        if let Some(x) = last.filter(|_| live < half) {
            (re[live], im[live]) = (x, 0.0);
            live += 1;
        }
        // The first pass reads only the inputs up to the next multiple of four when it can
        // skip the rest (a radix-4 pass of a multiple of 16 points); else all of them.
        let first_prunes = half % 16 == 0;
        let padded = if first_prunes {
            live.next_multiple_of(4).min(half)
        } else {
            half
        };
        re[live..padded].fill(0.0);
        im[live..padded].fill(0.0);
        let mut in_first = true;
        for (s, stage) in self.stages.iter().enumerate() {
            // Only the first pass sees the padding: its outputs interleave its inputs.
            let live = if s == 0 { padded } else { half };
            if in_first {
                stage.run(re, im, re2, im2, live);
            } else {
                stage.run(re2, im2, re, im, live);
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
        let end = half.min(bins).max(1);
        // Four bins at a time, then the rest one by one: the same operations on each bin.
        let mut k = 1;
        while k + 4 <= end {
            let mirror =
                |values: &[f32]| Lanes::new(core::array::from_fn(|l| values[half - k - l]));
            let x = split_bin(
                (Lanes::load(&re[k..]), Lanes::load(&im[k..])),
                (mirror(re), mirror(im)),
                (
                    Lanes::load(&self.split_re[k..]),
                    Lanes::load(&self.split_im[k..]),
                ),
                Lanes::splat(0.5),
            );
            x.store(&mut power[k..]);
            k += 4;
        }
        for k in k..end {
            power[k] = split_bin(
                (re[k], im[k]),
                (re[half - k], im[half - k]),
                (self.split_re[k], self.split_im[k]),
                0.5,
            );
        }
    }
}

/// `|X[k]|^2` from the half-length transform's `a = Z[k]` and `m = Z[h-k]` and the twiddle
/// `w = w^k`: `X[k] = (a + conj m) / 2 + w (a - conj m) / 2i`. `half` is 0.5.
#[inline(always)]
fn split_bin<T>(a: (T, T), m: (T, T), w: (T, T), half: T) -> T
where
    T: Copy + core::ops::Add<Output = T> + core::ops::Sub<Output = T> + core::ops::Mul<Output = T>,
{
    let ((a_re, a_im), (m_re, m_im), (w_re, w_im)) = (a, m, w);
    // With b = conj m: a + b and a - b; subtracting m_im is adding -m_im, bit for bit.
    let (even_re, even_im) = ((a_re + m_re) * half, (a_im - m_im) * half);
    // (a - b) / 2i = (im, -re) / 2 of (a - b).
    let (odd_re, odd_im) = ((a_im + m_im) * half, (m_re - a_re) * half);
    let x_re = even_re + (w_re * odd_re - w_im * odd_im);
    let x_im = even_im + (w_re * odd_im + w_im * odd_re);
    x_re * x_re + x_im * x_im
}

impl Stage {
    fn new(radix: usize, span: usize) -> Self {
        let mut twiddle_re = Vec::with_capacity((radix - 1) * span);
        let mut twiddle_im = Vec::with_capacity((radix - 1) * span);
        for r in 1..radix {
            for k in 0..span {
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

    /// One pass from (`re`, `im`) into (`out_re`, `out_im`); inputs from `live` on are zero.
    fn run(&self, re: &[f32], im: &[f32], out_re: &mut [f32], out_im: &mut [f32], live: usize) {
        let q = re.len() / self.radix;
        match (self.radix, self.span) {
            (4, 1) if q % 4 == 0 => radix4_first(re, im, out_re, out_im, live),
            (4, span) if span % 4 == 0 => self.blocked::<4>(re, im, out_re, out_im),
            (2, span) if span % 4 == 0 => self.blocked::<2>(re, im, out_re, out_im),
            _ => self.any(re, im, out_re, out_im),
        }
    }

    /// A pass whose span is a multiple of 4, block by block: the butterflies of a block share
    /// their twiddle row, and four consecutive ones read and write adjacent elements.
    fn blocked<const RADIX: usize>(
        &self,
        re: &[f32],
        im: &[f32],
        out_re: &mut [f32],
        out_im: &mut [f32],
    ) {
        let n = re.len();
        let (q, span) = (n / RADIX, self.span);
        let (tw_re, tw_im) = (&self.twiddle_re, &self.twiddle_im);
        let blocks = out_re[..n]
            .chunks_exact_mut(RADIX * span)
            .zip(out_im[..n].chunks_exact_mut(RADIX * span));
        for (b, (block_re, block_im)) in blocks.enumerate() {
            let j = b * span;
            let in_re: [&[f32]; RADIX] = core::array::from_fn(|r| &re[r * q + j..][..span]);
            let in_im: [&[f32]; RADIX] = core::array::from_fn(|r| &im[r * q + j..][..span]);
            let rows_re = rows::<RADIX>(block_re, span);
            let rows_im = rows::<RADIX>(block_im, span);
            let mut k = 0;
            while k + 4 <= span {
                let mut v_re = [Lanes::splat(0.0); 4];
                let mut v_im = [Lanes::splat(0.0); 4];
                for r in 0..RADIX {
                    (v_re[r], v_im[r]) = (Lanes::load(&in_re[r][k..]), Lanes::load(&in_im[r][k..]));
                    if r > 0 {
                        let w = (r - 1) * span + k;
                        let (w_re, w_im) = (Lanes::load(&tw_re[w..]), Lanes::load(&tw_im[w..]));
                        (v_re[r], v_im[r]) = complex_mul(v_re[r], v_im[r], w_re, w_im);
                    }
                }
                let (y_re, y_im) = if RADIX == 4 {
                    butterfly4(v_re, v_im)
                } else {
                    butterfly2(v_re, v_im)
                };
                for r in 0..RADIX {
                    y_re[r].store(&mut rows_re[r][k..]);
                    y_im[r].store(&mut rows_im[r][k..]);
                }
                k += 4;
            }
        }
    }

    /// Any pass (short transforms), lane by lane where outputs are not adjacent.
    fn any(&self, re: &[f32], im: &[f32], out_re: &mut [f32], out_im: &mut [f32]) {
        let n = re.len();
        let (q, span) = (n / self.radix, self.span);
        let mut j = 0;
        while j < q {
            // Lanes past `q` (only when q < 4) read zeros and are not stored.
            let lanes = (q - j).min(4);
            let gather = |values: &[f32], at: &dyn Fn(usize) -> usize| -> Lanes {
                Lanes::new(core::array::from_fn(|l| {
                    if l < lanes {
                        values[at(j + l)]
                    } else {
                        0.0
                    }
                }))
            };
            let mut v_re = [Lanes::splat(0.0); 4];
            let mut v_im = [Lanes::splat(0.0); 4];
            for r in 0..self.radix {
                let input = |jl: usize| jl + r * q;
                (v_re[r], v_im[r]) = (gather(re, &input), gather(im, &input));
                if r > 0 {
                    let twiddle = |jl: usize| (r - 1) * span + jl % span;
                    let (w_re, w_im) = (
                        gather(&self.twiddle_re, &twiddle),
                        gather(&self.twiddle_im, &twiddle),
                    );
                    (v_re[r], v_im[r]) = complex_mul(v_re[r], v_im[r], w_re, w_im);
                }
            }
            let (y_re, y_im) = if self.radix == 4 {
                butterfly4(v_re, v_im)
            } else {
                butterfly2(v_re, v_im)
            };
            for r in 0..self.radix {
                let (yr, yi) = (y_re[r].to_array(), y_im[r].to_array());
                for l in 0..lanes {
                    let jl = j + l;
                    let at = (jl / span) * span * self.radix + jl % span + r * span;
                    out_re[at] = yr[l];
                    out_im[at] = yi[l];
                }
            }
            j += 4;
        }
    }
}

/// The first radix-4 pass: all twiddles are 1, and butterfly `j` writes `4j .. 4j + 4`.
/// Inputs from `live` on are zero (the frame's padding): rows wholly in it are not read, and
/// butterflies whose inputs are all in it write zeros.
fn radix4_first(re: &[f32], im: &[f32], out_re: &mut [f32], out_im: &mut [f32], live: usize) {
    let n = re.len();
    let q = n / 4;
    let outputs = out_re[..n]
        .chunks_exact_mut(16)
        .zip(out_im[..n].chunks_exact_mut(16));
    for (g, (o_re, o_im)) in outputs.enumerate() {
        let j = 4 * g;
        // Rows 0 .. rows hold inputs below `live` (inputs are read in fours, and `live` is a
        // multiple of four or `n`).
        let rows = (0..4).take_while(|r| j + r * q < live).count();
        let (y_re, y_im) = if rows == 0 {
            ([Lanes::splat(0.0); 4], [Lanes::splat(0.0); 4])
        } else {
            let mut v_re = [Lanes::splat(0.0); 4];
            let mut v_im = [Lanes::splat(0.0); 4];
            for r in 0..rows {
                v_re[r] = Lanes::load(&re[j + r * q..]);
                v_im[r] = Lanes::load(&im[j + r * q..]);
            }
            butterfly4_pruned(v_re, v_im, rows)
        };
        // Lane l of y[r] goes to 4 (j + l) + r: a 4 x 4 transpose.
        let (y_re, y_im) = (Lanes::transpose(y_re), Lanes::transpose(y_im));
        for l in 0..4 {
            y_re[l].store(&mut o_re[4 * l..]);
            y_im[l].store(&mut o_im[4 * l..]);
        }
    }
}

/// Splits a block of `radix * span` outputs into its `radix` rows of `span`.
fn rows<const RADIX: usize>(block: &mut [f32], span: usize) -> [&mut [f32]; RADIX] {
    let mut rest = block;
    core::array::from_fn(|_| {
        let (row, tail) = core::mem::take(&mut rest).split_at_mut(span);
        rest = tail;
        row
    })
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
    odd_even4((a0_re, a0_im), (a1_re, a1_im), (a2_re, a2_im), (d_re, d_im))
}

/// [`butterfly4`] when only `v[..rows]` can be nonzero: the additions of a zero input are
/// left out (they could only change the sign of a zero).
#[inline(always)]
fn butterfly4_pruned(v_re: [Lanes; 4], v_im: [Lanes; 4], rows: usize) -> ([Lanes; 4], [Lanes; 4]) {
    match rows {
        4 => butterfly4(v_re, v_im),
        3 => odd_even4(
            (v_re[0] + v_re[2], v_im[0] + v_im[2]),
            (v_re[0] - v_re[2], v_im[0] - v_im[2]),
            (v_re[1], v_im[1]),
            (v_re[1], v_im[1]),
        ),
        2 => odd_even4(
            (v_re[0], v_im[0]),
            (v_re[0], v_im[0]),
            (v_re[1], v_im[1]),
            (v_re[1], v_im[1]),
        ),
        _ => ([v_re[0]; 4], [v_im[0]; 4]),
    }
}

/// The last step of [`butterfly4`]: outputs `a0 + a2`, `a1 - i d`, `a0 - a2`, `a1 + i d`.
#[inline(always)]
fn odd_even4(
    a0: (Lanes, Lanes),
    a1: (Lanes, Lanes),
    a2: (Lanes, Lanes),
    d: (Lanes, Lanes),
) -> ([Lanes; 4], [Lanes; 4]) {
    (
        [a0.0 + a2.0, a1.0 + d.1, a0.0 - a2.0, a1.0 - d.1],
        [a0.1 + a2.1, a1.1 - d.0, a0.1 - a2.1, a1.1 + d.0],
    )
}

/// The forward 2-point DFT of `v[..2]` (the other lanes pass through).
#[inline(always)]
fn butterfly2(v_re: [Lanes; 4], v_im: [Lanes; 4]) -> ([Lanes; 4], [Lanes; 4]) {
    (
        [v_re[0] + v_re[1], v_re[0] - v_re[1], v_re[2], v_re[3]],
        [v_im[0] + v_im[1], v_im[0] - v_im[1], v_im[2], v_im[3]],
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

    #[test]
    fn a_short_frame_is_the_zero_padded_frame_and_windowing_is_exact() {
        for (n, samples) in [
            (16usize, 5usize),
            (32, 17),
            (512, 402),
            (2048, 1202),
            (4096, 2402),
        ] {
            let frame: Vec<f32> = (0..samples)
                .map(|i| libm::sinf(i as f32 * 0.21) + 0.3 * libm::cosf(i as f32 * 0.05))
                .collect();
            let window: Vec<f32> = (0..samples).map(|i| 0.5 + i as f32 / n as f32).collect();
            let mean = 0.125;
            let mut padded: Vec<f32> = frame
                .iter()
                .zip(&window)
                .map(|(x, w)| (x - mean) * w)
                .collect();
            let mut spectrum = RealPowerSpectrum::new(n);
            let bins = spectrum.bins();
            let mut short = vec![0.0; bins];
            spectrum.compute_bins(&padded, &mut short, bins);
            let mut windowed = vec![0.0; bins];
            spectrum.compute_windowed_bins(&frame, &window, mean, &mut windowed, bins);
            padded.resize(n, 0.0);
            let mut full = vec![0.0; bins];
            spectrum.compute_bins(&padded, &mut full, bins);
            assert_eq!(short, full, "n = {n}");
            assert_eq!(windowed, full, "n = {n}");
        }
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
