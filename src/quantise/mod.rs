//! Vector quantisation: k-means++ codebooks, one per acoustic feature group.

#[cfg(not(target_arch = "wasm32"))]
mod kmeans;

#[cfg(not(target_arch = "wasm32"))]
pub use kmeans::{kmeans, KMeansResult, KMeansSettings};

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

/// Squared Euclidean distance from `v` to the nearest centroid of `book`.
#[inline]
pub fn nearest_distance(book: &Codebook, v: &[f32]) -> f32 {
    nearest(&book.centroids, book.dims, v).1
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
