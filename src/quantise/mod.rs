//! Vector quantisation: k-means++ codebooks, one per acoustic feature group.

#[cfg(not(target_arch = "wasm32"))]
mod kmeans;

#[cfg(not(target_arch = "wasm32"))]
pub use kmeans::{kmeans, KMeansResult, KMeansSettings};

use crate::kernels::Lanes;
use serde::{Deserialize, Serialize};

/// A codebook of `len()` centroids of dimension `dims`, stored row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Codebook {
    /// Vector dimension.
    pub dims: usize,
    /// Centroids, row-major `[centroid][dim]`.
    pub centroids: Vec<f32>,
}

impl Codebook {
    /// Number of centroids (the alphabet size of the HMMs fed by this codebook).
    pub fn len(&self) -> usize {
        self.centroids.len().checked_div(self.dims).unwrap_or(0)
    }

    /// True when the codebook has no centroid.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of the centroid nearest to `v` (squared Euclidean; ties go to the lower index).
    #[inline]
    pub fn encode(&self, v: &[f32]) -> u8 {
        nearest(&self.centroids, self.dims, v).0 as u8
    }
}

/// A [`Codebook`] laid out for fast encoding: centroids in blocks of four, each block dimension
/// by dimension, so that four distances are summed at once (one [`Lanes`]). Each lane adds the
/// same squares in the same order as [`Codebook::encode`], and the blocks are scanned in index
/// order with the same comparison, so the symbols are identical.
#[derive(Clone, Debug, PartialEq)]
pub struct LaneCodebook {
    dims: usize,
    len: usize,
    /// Centroid `4b + l`'s dimension `d` at `(b * dims + d) * 4 + l`; missing centroids of the
    /// last block are zeros that are never chosen.
    blocks: Vec<f32>,
}

impl LaneCodebook {
    /// The layout of `codebook`.
    pub fn new(codebook: &Codebook) -> Self {
        let (dims, len) = (codebook.dims, codebook.len());
        let mut blocks = vec![0.0; len.div_ceil(4) * dims * 4];
        for (i, centroid) in codebook.centroids.chunks_exact(dims.max(1)).enumerate() {
            for (d, &x) in centroid.iter().enumerate() {
                blocks[((i / 4) * dims + d) * 4 + i % 4] = x;
            }
        }
        Self { dims, len, blocks }
    }

    /// [`Codebook::encode`]: the index of the centroid nearest to `v`.
    #[inline]
    pub fn encode(&self, v: &[f32]) -> u8 {
        let mut best = (0usize, f32::INFINITY);
        if self.dims == 0 {
            return 0;
        }
        for (b, block) in self.blocks.chunks_exact(self.dims * 4).enumerate() {
            let mut d = Lanes::splat(0.0);
            for (c, &x) in block.chunks_exact(4).zip(v) {
                let e = Lanes::load(c) - Lanes::splat(x);
                d = d + e * e;
            }
            for (l, d) in d.to_array().into_iter().enumerate() {
                let i = 4 * b + l;
                if i < self.len && d < best.1 {
                    best = (i, d);
                }
            }
        }
        best.0 as u8
    }
}

/// Nearest row of `centroids` to `v`: (index, squared distance).
#[inline]
pub(crate) fn nearest(centroids: &[f32], dims: usize, v: &[f32]) -> (usize, f32) {
    let mut best = (0usize, f32::INFINITY);
    for (i, c) in centroids.chunks_exact(dims).enumerate() {
        let mut d = 0.0f32;
        for (a, b) in c.iter().zip(v.iter()) {
            let e = a - b;
            d += e * e;
        }
        if d < best.1 {
            best = (i, d);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lane_layout_encodes_like_the_codebook() {
        // Odd sizes, a duplicate centroid (ties go to the lower index) and a NaN input.
        for (dims, len) in [(3usize, 16usize), (7, 13), (5, 1), (6, 4)] {
            let mut centroids: Vec<f32> = (0..dims * len)
                .map(|i| libm::sinf(i as f32 * 1.7) * 2.0)
                .collect();
            if len > 2 {
                let (a, b) = centroids.split_at_mut(dims);
                b[dims..2 * dims].copy_from_slice(a);
            }
            let codebook = Codebook { dims, centroids };
            let lanes = LaneCodebook::new(&codebook);
            for k in 0..500 {
                let mut v: Vec<f32> = (0..dims)
                    .map(|d| libm::cosf((k * dims + d) as f32 * 0.37) * 2.5)
                    .collect();
                if k == 7 {
                    v[0] = f32::NAN;
                }
                if k == 9 {
                    v.copy_from_slice(&codebook.centroids[..dims]);
                }
                assert_eq!(
                    lanes.encode(&v),
                    codebook.encode(&v),
                    "dims {dims}, vector {k}"
                );
            }
        }
    }
}
