//! Three baselines trained on the same split as the model: energy -> shape (linear), frame-wise
//! nearest neighbour in MFCC space, and ridge regression from MFCC with +-6 frames of context.

use crate::decoding::FRAMES_PER_FACE;
use crate::face::{FaceShape, SHAPE_DIMS};
use crate::features::FEATURE_DIMS;
use crate::training::PreparedClip;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// Static coefficients of a feature frame: E and c1..c12 (indices into the 27-D layout).
const STATIC: [usize; 13] = [0, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14];
/// Context of the ridge baseline, in face frames each side (the issue's +-6).
pub const RIDGE_CONTEXT: usize = 6;

/// Mean 27-D feature vector of face frame `j` (the refiners' input, `crate::refine`).
fn face_features(p: &PreparedClip, j: usize) -> [f32; FEATURE_DIMS] {
    crate::refine::face_mean(&p.features, j)
}

fn tracked(p: &PreparedClip) -> impl Iterator<Item = usize> + '_ {
    (0..p.faces.len()).filter(|&j| p.voiced_faces[j] || p.silent_faces[j])
}

/// A linear map from input vectors to face shapes, `shape = W^T [x, 1]`, fitted by ridge regression.
#[derive(Clone, Debug)]
pub struct LinearMap {
    weights: DMatrix<f64>,
    mean: Vec<f64>,
    scale: Vec<f64>,
}

impl LinearMap {
    fn fit(xs: &[Vec<f64>], ys: &[FaceShape], lambda: f64) -> Self {
        let d = xs.first().map_or(0, |x| x.len());
        let n = xs.len().max(1) as f64;
        let mut mean = vec![0.0; d];
        for x in xs {
            for (m, v) in mean.iter_mut().zip(x) {
                *m += v / n;
            }
        }
        let mut scale = vec![0.0; d];
        for x in xs {
            for ((s, v), m) in scale.iter_mut().zip(x).zip(&mean) {
                *s += (v - m).powi(2) / n;
            }
        }
        scale.iter_mut().for_each(|s| *s = s.sqrt().max(1e-9));
        let mut xtx = DMatrix::<f64>::zeros(d + 1, d + 1);
        let mut xty = DMatrix::<f64>::zeros(d + 1, SHAPE_DIMS);
        let mut row = DVector::<f64>::zeros(d + 1);
        for (x, y) in xs.iter().zip(ys) {
            for (i, ((v, m), sc)) in x.iter().zip(&mean).zip(&scale).enumerate() {
                row[i] = (v - m) / sc;
            }
            row[d] = 1.0;
            xtx.ger(1.0, &row, &row, 1.0);
            for (c, &v) in y.xy.iter().enumerate() {
                for i in 0..=d {
                    xty[(i, c)] += row[i] * v as f64;
                }
            }
        }
        for i in 0..d {
            xtx[(i, i)] += lambda;
        }
        let weights = xtx
            .cholesky()
            .map(|c| c.solve(&xty))
            .unwrap_or_else(|| DMatrix::zeros(d + 1, SHAPE_DIMS));
        Self {
            weights,
            mean,
            scale,
        }
    }

    fn predict(&self, x: &[f64]) -> FaceShape {
        let d = self.mean.len();
        let mut s = FaceShape::default();
        for (c, o) in s.xy.iter_mut().enumerate() {
            let mut v = self.weights[(d, c)];
            for (i, ((xi, m), sc)) in x
                .iter()
                .zip(&self.mean)
                .zip(&self.scale)
                .enumerate()
                .take(d)
            {
                v += (xi - m) / sc * self.weights[(i, c)];
            }
            *o = v as f32;
        }
        s
    }
}

/// Energy alone -> shape, a linear fit on the face frame's mean normalised log energy.
pub struct EnergyBaseline(LinearMap);

impl EnergyBaseline {
    /// Fits on the tracked frames of `train`.
    pub fn fit(train: &[PreparedClip]) -> Self {
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for p in train {
            for j in tracked(p) {
                xs.push(vec![face_features(p, j)[0] as f64]);
                ys.push(p.faces[j]);
            }
        }
        Self(LinearMap::fit(&xs, &ys, 1e-6))
    }

    /// Predicts every face frame of `clip`.
    pub fn predict(&self, clip: &PreparedClip) -> Vec<FaceShape> {
        (0..clip.faces.len())
            .map(|j| self.0.predict(&[face_features(clip, j)[0] as f64]))
            .collect()
    }
}

fn static_vector(p: &PreparedClip, j: usize) -> Vec<f32> {
    let mut v = Vec::with_capacity(FRAMES_PER_FACE * STATIC.len());
    for k in j * FRAMES_PER_FACE..(j + 1) * FRAMES_PER_FACE {
        let f = p.features.get(k).copied().unwrap_or([0.0; FEATURE_DIMS]);
        v.extend(STATIC.iter().map(|&i| f[i]));
    }
    v
}

/// Frame-wise nearest neighbour: the training face whose four frames of static MFCC + energy are
/// closest.
pub struct NearestBaseline {
    keys: Vec<f32>,
    shapes: Vec<FaceShape>,
    dims: usize,
}

impl NearestBaseline {
    /// Indexes up to `max_frames` tracked training frames (evenly subsampled).
    pub fn fit(train: &[PreparedClip], max_frames: usize) -> Self {
        let all: Vec<(usize, usize)> = train
            .iter()
            .enumerate()
            .flat_map(|(c, p)| tracked(p).map(move |j| (c, j)))
            .collect();
        let stride = all.len().div_ceil(max_frames.max(1)).max(1);
        let dims = FRAMES_PER_FACE * STATIC.len();
        let mut keys = Vec::new();
        let mut shapes = Vec::new();
        for &(c, j) in all.iter().step_by(stride) {
            keys.extend(static_vector(&train[c], j));
            shapes.push(train[c].faces[j]);
        }
        Self { keys, shapes, dims }
    }

    /// Predicts every face frame of `clip`.
    pub fn predict(&self, clip: &PreparedClip) -> Vec<FaceShape> {
        (0..clip.faces.len())
            .into_par_iter()
            .map(|j| {
                let q = static_vector(clip, j);
                let (i, _) = crate::quantise::nearest(&self.keys, self.dims, &q);
                self.shapes.get(i).copied().unwrap_or_default()
            })
            .collect()
    }
}

fn context_vector(p: &PreparedClip, j: usize, context: usize) -> Vec<f64> {
    let n = p.faces.len() as isize;
    let c = context as isize;
    let mut v = Vec::with_capacity((2 * context + 1) * FEATURE_DIMS);
    for d in -c..=c {
        let k = (j as isize + d).clamp(0, n - 1) as usize;
        v.extend(face_features(p, k).iter().map(|&x| x as f64));
    }
    v
}

/// Ridge regression from the 27-D features of face frames j-c..j+c to the shape of frame j.
pub struct RidgeBaseline(LinearMap, usize);

impl RidgeBaseline {
    /// Fits on the tracked frames of `train` with `context` face frames each side.
    pub fn fit(train: &[PreparedClip], lambda: f64, context: usize) -> Self {
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for p in train {
            for j in tracked(p) {
                xs.push(context_vector(p, j, context));
                ys.push(p.faces[j]);
            }
        }
        Self(LinearMap::fit(&xs, &ys, lambda), context)
    }

    /// Predicts every face frame of `clip`.
    pub fn predict(&self, clip: &PreparedClip) -> Vec<FaceShape> {
        (0..clip.faces.len())
            .map(|j| self.0.predict(&context_vector(clip, j, self.1)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::score_clip;
    use crate::face::slot_of;

    /// A tiny corpus clip: face frame j has log energy `e(j)` in all four of its acoustic frames,
    /// c1 = `-e(j)`, and a mouth whose lip height is `0.1 * e(j)` (a shape linear in energy).
    fn clip(id: &str, energies: &[f32]) -> PreparedClip {
        let mut features = Vec::new();
        let mut faces = Vec::new();
        for &e in energies {
            let mut f = [0.0f32; FEATURE_DIMS];
            f[0] = e;
            f[3] = -e;
            features.extend([f; FRAMES_PER_FACE]);
            let mut s = FaceShape::default();
            s.xy[2 * slot_of(66).expect("the test's input is valid") + 1] = 0.1 * e;
            s.xy[2 * slot_of(54).expect("the test's input is valid")] = 0.5 + 0.02 * e;
            faces.push(s);
        }
        PreparedClip {
            id: id.into(),
            features,
            faces,
            voiced_faces: energies.iter().map(|&e| e > 0.0).collect(),
            silent_faces: energies.iter().map(|&e| e <= 0.0).collect(),
            nose: None,
            means: [0.0; 13],
            threshold: 0.0,
            spread: [1.0; 13],
            any_voiced: true,
        }
    }

    fn energies(seed: u32, n: usize) -> Vec<f32> {
        let mut x = seed;
        (0..n)
            .map(|_| {
                x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                ((x >> 16) % 100) as f32 / 100.0
            })
            .collect()
    }

    fn lip_height_r(predicted: &[FaceShape], truth: &PreparedClip) -> f64 {
        let found = vec![true; truth.faces.len()];
        score_clip(&truth.id, predicted, None, &truth.faces, &found).lip_height_r
    }

    #[test]
    fn every_baseline_learns_a_shape_that_is_a_function_of_the_sound() {
        let train = [clip("a", &energies(1, 60)), clip("b", &energies(2, 60))];
        let test = clip("t", &energies(3, 40));
        let energy = EnergyBaseline::fit(&train).predict(&test);
        let ridge = RidgeBaseline::fit(&train, 1e-3, 2).predict(&test);
        let nearest = NearestBaseline::fit(&train, 1_000).predict(&test);
        for (name, predicted) in [
            ("energy", &energy),
            ("ridge", &ridge),
            ("nearest", &nearest),
        ] {
            assert_eq!(predicted.len(), test.faces.len(), "{name}");
            let r = lip_height_r(predicted, &test);
            assert!(r > 0.99, "{name}: r = {r}");
        }
        // A linear map of energy is exact for the linear baselines.
        for (j, s) in energy.iter().enumerate() {
            assert!(
                (s.lip_height() - test.faces[j].lip_height()).abs() < 1e-4,
                "frame {j}"
            );
        }
        // Nearest neighbour returns training shapes: on a training clip, its own.
        let own = NearestBaseline::fit(&train, 1_000).predict(&train[0]);
        assert_eq!(own, train[0].faces);
    }
}
