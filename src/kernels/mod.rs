//! Numeric kernels shared by the pipeline stages.
//!
//! Written lane by lane with a fixed order of operations, so that the compiler may run the lanes
//! in SIMD registers (SSE natively, `simd128` in wasm) without changing a single bit of the
//! result: native and wasm builds agree exactly.

mod lanes;

pub use lanes::Lanes;

/// Dot product of `a` and `b` over their common length.
///
/// Four running sums take every fourth product (one SIMD register, and four independent chains
/// instead of one long one); they are added pairwise, then the products of the last
/// `len % 4` elements in order.
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f32; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f32 = a4
        .remainder()
        .iter()
        .zip(b4.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in a4.zip(b4) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::dot;

    #[test]
    fn dot_matches_the_exact_sum() {
        for n in [0usize, 1, 3, 4, 5, 17, 1202] {
            let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..n).map(|i| 0.5 + (i as f32 * 1.9).cos()).collect();
            let exact: f64 = a
                .iter()
                .zip(&b)
                .map(|(x, y)| f64::from(*x) * f64::from(*y))
                .sum();
            assert!(
                (f64::from(dot(&a, &b)) - exact).abs() <= 1e-5 * (1.0 + n as f64),
                "n = {n}"
            );
        }
    }

    #[test]
    fn dot_uses_the_common_length() {
        assert_eq!(dot(&[1.0, 2.0, 3.0], &[4.0, 5.0]), 14.0);
    }
}
