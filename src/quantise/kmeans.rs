//! Lloyd's k-means with k-means++ seeding, deterministic for a given seed.

use super::nearest;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Settings of a k-means run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KMeansSettings {
    /// Number of clusters.
    pub k: usize,
    /// Upper bound on Lloyd iterations.
    pub max_iterations: usize,
    /// Stop when the relative decrease of the total distortion falls below this.
    pub tolerance: f64,
    /// Seed of the k-means++ draws.
    pub seed: u64,
}

/// Result of a k-means run.
#[derive(Clone, Debug, PartialEq)]
pub struct KMeansResult {
    /// Centroids, row-major.
    pub centroids: Vec<f32>,
    /// Cluster of every input row.
    pub labels: Vec<u32>,
    /// Total squared distance of the rows to their centroids.
    pub distortion: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// Clusters the rows of `data` (row-major, `dims` columns) into `settings.k` clusters.
///
/// With fewer distinct rows than `k`, surplus centroids duplicate existing ones (they stay empty).
/// Assignment runs in parallel natively; sums run in row order, so the result does not depend on
/// the thread count.
#[cfg(not(target_arch = "wasm32"))]
pub fn kmeans(data: &[f32], dims: usize, settings: &KMeansSettings) -> KMeansResult {
    use rayon::prelude::*;
    let rows = data.len().checked_div(dims).unwrap_or(0);
    let k = settings.k.max(1);
    if rows == 0 {
        return KMeansResult {
            centroids: vec![0.0; k * dims],
            labels: vec![],
            distortion: 0.0,
            iterations: 0,
        };
    }
    let mut centroids = seed_plus_plus(data, dims, rows, k, settings.seed);
    let mut labels = vec![0u32; rows];
    let mut previous = f64::INFINITY;
    let mut distortion = 0.0;
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        let assigned: Vec<(u32, f32)> = data
            .par_chunks_exact(dims)
            .map(|row| {
                let (i, d) = nearest(&centroids, dims, row);
                (i as u32, d)
            })
            .collect();
        distortion = assigned.iter().map(|&(_, d)| d as f64).sum();
        for (l, &(i, _)) in labels.iter_mut().zip(assigned.iter()) {
            *l = i;
        }
        iterations += 1;
        let mut sums = vec![0.0f64; k * dims];
        let mut counts = vec![0usize; k];
        for (row, &l) in data.chunks_exact(dims).zip(labels.iter()) {
            let l = l as usize;
            counts[l] += 1;
            for (s, &v) in sums[l * dims..(l + 1) * dims].iter_mut().zip(row) {
                *s += v as f64;
            }
        }
        for c in 0..k {
            if counts[c] > 0 {
                for d in 0..dims {
                    centroids[c * dims + d] = (sums[c * dims + d] / counts[c] as f64) as f32;
                }
            }
        }
        if previous.is_finite() && (previous - distortion) <= settings.tolerance * previous {
            break;
        }
        previous = distortion;
    }
    KMeansResult {
        centroids,
        labels,
        distortion,
        iterations,
    }
}

/// k-means++ seeding: each new centroid is drawn with probability proportional to the squared
/// distance to the nearest centroid chosen so far.
#[cfg(not(target_arch = "wasm32"))]
fn seed_plus_plus(data: &[f32], dims: usize, rows: usize, k: usize, seed: u64) -> Vec<f32> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut centroids = Vec::with_capacity(k * dims);
    let first = rng.gen_range(0..rows);
    centroids.extend_from_slice(&data[first * dims..(first + 1) * dims]);
    let mut closest: Vec<f64> = data
        .chunks_exact(dims)
        .map(|row| nearest(&centroids, dims, row).1 as f64)
        .collect();
    while centroids.len() < k * dims {
        let total: f64 = closest.iter().sum();
        let pick = if total > 0.0 {
            let mut target = rng.gen::<f64>() * total;
            let mut pick = rows - 1;
            for (i, &d) in closest.iter().enumerate() {
                if target < d {
                    pick = i;
                    break;
                }
                target -= d;
            }
            pick
        } else {
            rng.gen_range(0..rows)
        };
        let start = centroids.len();
        centroids.extend_from_slice(&data[pick * dims..(pick + 1) * dims]);
        let newest = &centroids[start..start + dims];
        for (c, row) in closest.iter_mut().zip(data.chunks_exact(dims)) {
            let d: f32 = row.iter().zip(newest).map(|(a, b)| (a - b) * (a - b)).sum();
            *c = c.min(d as f64);
        }
    }
    centroids
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blobs() -> Vec<f32> {
        let centres = [(0.0f32, 0.0f32), (10.0, 0.0), (0.0, 10.0)];
        let mut rng = Pcg64::seed_from_u64(7);
        let mut data = Vec::new();
        for i in 0..300 {
            let (cx, cy) = centres[i % 3];
            data.push(cx + rng.gen_range(-1.0..1.0));
            data.push(cy + rng.gen_range(-1.0..1.0));
        }
        data
    }

    #[test]
    fn finds_three_separated_blobs() {
        let data = blobs();
        let settings = KMeansSettings {
            k: 3,
            max_iterations: 50,
            tolerance: 1e-6,
            seed: 1,
        };
        let r = kmeans(&data, 2, &settings);
        // Every point of one blob shares a label, and the three blobs differ.
        for blob in 0..3 {
            let l = r.labels[blob];
            assert!(r.labels.iter().skip(blob).step_by(3).all(|&x| x == l));
        }
        assert_ne!(r.labels[0], r.labels[1]);
        assert_ne!(r.labels[1], r.labels[2]);
        assert!(r.distortion / 300.0 < 1.0);
    }

    #[test]
    fn same_seed_same_result_and_few_rows_are_fine() {
        let data = blobs();
        let s = KMeansSettings {
            k: 5,
            max_iterations: 20,
            tolerance: 0.0,
            seed: 3,
        };
        assert_eq!(kmeans(&data, 2, &s), kmeans(&data, 2, &s));
        let tiny = [1.0f32, 1.0, 1.0, 1.0];
        let r = kmeans(&tiny, 2, &s);
        assert_eq!(r.centroids.len(), 10);
        assert_eq!(r.labels, vec![0, 0]);
    }
}
