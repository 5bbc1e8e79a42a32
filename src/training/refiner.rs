//! Fitting the refiners (`crate::refine`) on the trained model's own decodings of the training
//! split: principal directions of the training shapes, then ridge regression of the residual
//! `truth - decoded` along them.

use super::PreparedClip;
use crate::corpus::Clip;
use crate::decoding::{
    run_realtime_with_features, synthesize, DecodeSettings, RealtimeOptions, Source,
};
use crate::face::{FaceShape, SHAPE_DIMS};
use crate::features::{self, Normalisation};
use crate::model::Model;
use crate::refine::{face_features, heard_voice, FaceFeatures, RefineContext, Refiner, Refiners};
use crate::smoothing::SmoothingSettings;
use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the refiners are fitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// A settings file may give any subset of the fields; a misspelt one is an error.
#[serde(default, deny_unknown_fields)]
pub struct RefineSettings {
    /// Context of the offline refiner.
    pub offline: RefineContext,
    /// Context of the real-time refiner (must be causal).
    pub realtime: RefineContext,
    /// Principal components of the offline refiner's residual.
    pub components: usize,
    /// Principal components of the real-time refiner's residual. It runs in the AudioWorklet
    /// for every face, and more past context delays the onset: 48 components with 15 / 8 faces
    /// gave r 0.818 on GRID but opened the mouth 8 ms later and cost 0.01 ms per face.
    pub realtime_components: usize,
    /// Ridge penalty on standardised inputs.
    pub lambda: f64,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            offline: RefineContext {
                features_past: 15,
                features_future: 15,
                decoded_past: 8,
                decoded_future: 8,
            },
            realtime: RefineContext {
                features_past: 10,
                features_future: 0,
                decoded_past: 6,
                decoded_future: 0,
            },
            components: 24,
            realtime_components: 24,
            lambda: 10.0,
        }
    }
}

/// One training clip as the refiner sees it.
struct Decoded<'a> {
    clip: &'a PreparedClip,
    features: Vec<FaceFeatures>,
    shapes: Vec<FaceShape>,
    sources: Vec<Source>,
}

/// Fits both refiners of `model` (which has none yet): the offline one on the training clips
/// `offline`, the real-time one on `live` (each the clips and their prepared data, in step);
/// the first `originals` clips of each are the originals, any others augmented copies.
pub fn fit_refiners(
    model: &Model,
    offline: (&[Clip], &[PreparedClip]),
    live: (&[Clip], &[PreparedClip]),
    originals: usize,
    settings: &RefineSettings,
    progress: &dyn super::Progress,
) -> Refiners {
    // The copies' faces are the originals' (retimed): either set gives nearly the same basis.
    let (mean_shape, basis) = principal_directions(
        offline.1,
        settings.components.max(settings.realtime_components),
    );
    let decode = DecodeSettings::recommended();
    let smoothing = SmoothingSettings::default();
    let decoded = |offline_fit: bool| -> Vec<Decoded> {
        let (clips, prepared) = if offline_fit { offline } else { live };
        (0..clips.len())
            .into_par_iter()
            .filter_map(|i| {
                let (c, p) = (&clips[i], &prepared[i]);
                let (frames, features) = if offline_fit {
                    let frames = synthesize(
                        model,
                        &c.audio.samples,
                        c.audio.sample_rate,
                        &decode,
                        &smoothing,
                    )
                    .ok()?
                    .frames;
                    let features = face_features(&p.features, frames.len());
                    (frames, features)
                } else {
                    let own = speaker_calibration(model, clips, i, originals)?;
                    run_realtime_with_features(
                        model,
                        &c.audio.samples,
                        c.audio.sample_rate,
                        own,
                        RealtimeOptions::live(),
                    )
                    .ok()?
                    .into_iter()
                    .unzip()
                };
                let n = frames.len().min(p.faces.len()).min(features.len());
                Some(Decoded {
                    clip: p,
                    features: features[..n].to_vec(),
                    shapes: frames[..n].iter().map(|f| f.shape).collect(),
                    sources: frames[..n].iter().map(|f| f.source).collect(),
                })
            })
            .collect()
    };
    let fit = |offline: bool, context: RefineContext, components: usize| -> Option<Refiner> {
        let basis = &basis[..components.min(basis.len() / SHAPE_DIMS) * SHAPE_DIMS];
        let clips = decoded(offline);
        // Offline, the faces before the first voice that the context does not reach are more
        // than 600 ms from speech: they keep the closed mouth. In real time every face before
        // the first voice is one, the last ones opening for the first word.
        let refiner = fit_one(
            &clips,
            context,
            &mean_shape,
            basis,
            settings.lambda,
            !offline,
        );
        progress.advance(1);
        refiner
    };
    Refiners {
        offline: fit(true, settings.offline, settings.components),
        realtime: fit(false, settings.realtime, settings.realtime_components),
    }
}

/// Fixed normalisation from another clip of clip `i`'s speaker ([`calibration_clip`]): it
/// stands in for the user's calibration, as in `lipsync eval`.
pub(super) fn speaker_calibration(
    model: &Model,
    clips: &[Clip],
    i: usize,
    originals: usize,
) -> Option<Normalisation> {
    let cal = &clips[calibration_clip(clips, i, originals)];
    let a = features::analyse(&cal.audio.samples, cal.audio.sample_rate, &model.frontend).ok()?;
    Some(Normalisation::fixed_from(&a))
}

/// The clip that calibrates clip `i` of `clips` (the first `originals` of them the originals,
/// any others augmented copies). An original calibrates on the nearest original before it of the
/// same speaker, as `lipsync eval` calibrates on another clip that went through the same room
/// and microphone. An augmented copy has no other clip with its own recipe, so it calibrates on
/// itself: another clip would be another room, microphone and voice, a mismatch the live path
/// never meets, and the real-time fits would learn to undo it.
fn calibration_clip(clips: &[Clip], i: usize, originals: usize) -> usize {
    let n = originals.min(clips.len());
    if i >= n {
        return i;
    }
    (1..n)
        .map(|k| (i + n - k) % n)
        // A corpus weight above 1 repeats clips: a clip never calibrates its own copy.
        .find(|&k| {
            clips[k].info.speaker == clips[i].info.speaker && clips[k].info.id != clips[i].info.id
        })
        .unwrap_or(i)
}

/// Mean and the `k` leading principal directions of the tracked training shapes.
pub(super) fn principal_directions(prepared: &[PreparedClip], k: usize) -> (FaceShape, Vec<f32>) {
    let shapes: Vec<&FaceShape> = prepared
        .iter()
        .flat_map(|p| p.voiced_shapes().chain(p.silent_shapes()))
        .collect();
    let n = shapes.len().max(1) as f64;
    let mut mean = [0.0f64; SHAPE_DIMS];
    for s in &shapes {
        for (m, v) in mean.iter_mut().zip(s.xy.iter()) {
            *m += *v as f64 / n;
        }
    }
    let mut cov = DMatrix::<f64>::zeros(SHAPE_DIMS, SHAPE_DIMS);
    for s in &shapes {
        let d = nalgebra::DVector::from_iterator(
            SHAPE_DIMS,
            s.xy.iter().zip(&mean).map(|(v, m)| *v as f64 - m),
        );
        cov.ger(1.0 / n, &d, &d, 1.0);
    }
    let eig = SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..SHAPE_DIMS).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut basis = Vec::with_capacity(k * SHAPE_DIMS);
    for &i in order.iter().take(k.min(SHAPE_DIMS)) {
        let col = eig.eigenvectors.column(i);
        // A fixed sign (largest coordinate positive) keeps the model bit-identical across runs.
        let big = col
            .iter()
            .copied()
            .fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
        let sign = if big < 0.0 { -1.0 } else { 1.0 };
        basis.extend(col.iter().map(|v| (v * sign) as f32));
    }
    let mut mean_shape = FaceShape::default();
    for (o, m) in mean_shape.xy.iter_mut().zip(mean) {
        *o = m as f32;
    }
    (mean_shape, basis)
}

/// Ridge regression of the residual coordinates on the context inputs.
fn fit_one(
    clips: &[Decoded],
    context: RefineContext,
    mean_shape: &FaceShape,
    basis: &[f32],
    lambda: f64,
    pre_voice_residual: bool,
) -> Option<Refiner> {
    let k = basis.len() / SHAPE_DIMS;
    let mut refiner = Refiner {
        context,
        mean_shape: *mean_shape,
        basis: basis.to_vec(),
        weights: Vec::new(),
        silence_residual: vec![0.0; k],
    };
    let d = refiner.inputs();
    let mut ridge = RidgeFit::new(d, k);
    let mut input = vec![0.0f32; d];
    let mut projections: Vec<f32> = Vec::new();
    let mut residual = vec![0.0f32; k];
    let mut silence_sum = vec![0.0f64; k];
    let mut silence_rows = 0usize;
    for c in clips {
        let n = c.shapes.len();
        projections.resize(n * k, 0.0);
        for (p, s) in projections.chunks_exact_mut(k).zip(&c.shapes) {
            refiner.project(s, p);
        }
        let clamp = |j: usize, o: isize| (j as isize + o).clamp(0, n as isize - 1) as usize;
        for j in 0..n {
            let tracked = c.clip.voiced_faces[j] || c.clip.silent_faces[j];
            if !tracked {
                continue;
            }
            let residual_of = |out: &mut [f32]| {
                let mut diff = c.clip.faces[j];
                for (x, y) in diff.xy.iter_mut().zip(c.shapes[j].xy.iter()) {
                    *x -= y;
                }
                for (r, row) in out.iter_mut().zip(basis.chunks_exact(SHAPE_DIMS)) {
                    *r = row.iter().zip(diff.xy.iter()).map(|(b, x)| b * x).sum();
                }
            };
            residual_of(&mut residual);
            if !heard_voice(&c.sources, j, &context) {
                for (s, r) in silence_sum.iter_mut().zip(&residual) {
                    *s += *r as f64;
                }
                silence_rows += 1;
                continue;
            }
            refiner.gather_inputs(
                |o| &c.features[clamp(j, o)],
                |o| {
                    let q = clamp(j, o);
                    &projections[q * k..(q + 1) * k]
                },
                &mut input,
            );
            ridge.add(&input, &residual);
        }
    }
    refiner.weights = ridge.solve(lambda)?;
    if pre_voice_residual {
        refiner.silence_residual = silence_sum
            .iter()
            .map(|s| (s / silence_rows.max(1) as f64) as f32)
            .collect();
    }
    refiner.validate().ok()?;
    Some(refiner)
}

/// Ridge regression of `k` outputs on `d` inputs, the normal equations accumulated over
/// blocks of rows in f64; inputs are centred and standardised so one penalty suits all.
pub(super) struct RidgeFit {
    d: usize,
    k: usize,
    xtx: DMatrix<f64>,
    xty: DMatrix<f64>,
    sum_x: Vec<f64>,
    sum_y: Vec<f64>,
    rows: usize,
    xb: DMatrix<f64>,
    yb: DMatrix<f64>,
    filled: usize,
}

impl RidgeFit {
    const BLOCK: usize = 2048;

    pub(super) fn new(d: usize, k: usize) -> Self {
        Self {
            d,
            k,
            xtx: DMatrix::zeros(d, d),
            xty: DMatrix::zeros(d, k),
            sum_x: vec![0.0; d],
            sum_y: vec![0.0; k],
            rows: 0,
            xb: DMatrix::zeros(Self::BLOCK, d),
            yb: DMatrix::zeros(Self::BLOCK, k),
            filled: 0,
        }
    }

    /// One row: inputs `x` (`d` long), outputs `y` (`k` long).
    pub(super) fn add(&mut self, x: &[f32], y: &[f32]) {
        for (i, v) in x.iter().enumerate() {
            self.xb[(self.filled, i)] = *v as f64;
        }
        for (i, v) in y.iter().enumerate() {
            self.yb[(self.filled, i)] = *v as f64;
        }
        self.filled += 1;
        if self.filled == Self::BLOCK {
            self.flush();
        }
    }

    fn flush(&mut self) {
        let x = self.xb.rows(0, self.filled);
        let y = self.yb.rows(0, self.filled);
        self.xtx += x.transpose() * x;
        self.xty += x.transpose() * y;
        for (s, c) in self.sum_x.iter_mut().zip(x.column_iter()) {
            *s += c.sum();
        }
        for (s, c) in self.sum_y.iter_mut().zip(y.column_iter()) {
            *s += c.sum();
        }
        self.rows += self.filled;
        self.filled = 0;
    }

    /// The weights, `k x (d + 1)` in raw input units with the bias last; `None` with no more
    /// rows than inputs or a singular system.
    pub(super) fn solve(mut self, lambda: f64) -> Option<Vec<f32>> {
        if self.filled > 0 {
            self.flush();
        }
        let (d, k) = (self.d, self.k);
        let (xtx, xty, sum_x, sum_y, rows) =
            (self.xtx, self.xty, self.sum_x, self.sum_y, self.rows);
        if rows <= d {
            return None;
        }
        let n = rows as f64;
        let mean_x: Vec<f64> = sum_x.iter().map(|s| s / n).collect();
        let mean_y: Vec<f64> = sum_y.iter().map(|s| s / n).collect();
        // Centre, then standardise so one penalty suits every input.
        let mut cov = xtx;
        for a in 0..d {
            for b in 0..d {
                cov[(a, b)] -= n * mean_x[a] * mean_x[b];
            }
        }
        let scale: Vec<f64> = (0..d).map(|i| (cov[(i, i)] / n).sqrt().max(1e-9)).collect();
        let mut cxy = xty;
        for a in 0..d {
            for c in 0..k {
                cxy[(a, c)] -= n * mean_x[a] * mean_y[c];
            }
        }
        for a in 0..d {
            for b in 0..d {
                cov[(a, b)] /= scale[a] * scale[b];
            }
            cov[(a, a)] += lambda;
            for c in 0..k {
                cxy[(a, c)] /= scale[a];
            }
        }
        let w = cov.cholesky()?.solve(&cxy);
        let mut weights = vec![0.0f32; k * (d + 1)];
        for c in 0..k {
            let row = &mut weights[c * (d + 1)..(c + 1) * (d + 1)];
            let mut bias = mean_y[c];
            for i in 0..d {
                let raw = w[(i, c)] / scale[i];
                row[i] = raw as f32;
                bias -= raw * mean_x[i];
            }
            row[d] = bias as f32;
        }
        Some(weights)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::Audio;
    use crate::corpus::{ClipInfo, Split};

    fn clip(id: &str, speaker: &str) -> Clip {
        Clip {
            info: ClipInfo {
                id: id.into(),
                speaker: speaker.into(),
                language: "en".into(),
                text: String::new(),
                seconds: 0.0,
                split: Split::Train,
            },
            audio: Audio {
                samples: Vec::new(),
                sample_rate: 16_000,
            },
            faces: Vec::new(),
            found: Vec::new(),
            nose_tip: None,
        }
    }

    #[test]
    fn originals_calibrate_on_another_original_and_copies_on_themselves() {
        // Three originals (the second one repeated by a corpus weight), then one copy of each.
        let clips: Vec<Clip> = [
            ("a", "s1"),
            ("b", "s1"),
            ("b", "s1"),
            ("c", "s2"),
            ("a~aug0", "s1"),
            ("b~aug0", "s1"),
            ("b~aug0", "s1"),
            ("c~aug0", "s2"),
        ]
        .iter()
        .map(|(id, speaker)| clip(id, speaker))
        .collect();
        // The previous original of the speaker, wrapping round among the originals only (not
        // to the last copy), never the clip's own repeat.
        assert_eq!(calibration_clip(&clips, 0, 4), 2);
        assert_eq!(calibration_clip(&clips, 1, 4), 0);
        assert_eq!(calibration_clip(&clips, 2, 4), 0);
        // The only clip of its speaker calibrates on itself.
        assert_eq!(calibration_clip(&clips, 3, 4), 3);
        for i in 4..8 {
            assert_eq!(calibration_clip(&clips, i, 4), i, "copy {i}");
        }
        // Without augmentation every clip is an original.
        assert_eq!(calibration_clip(&clips[..4], 0, 4), 2);
    }
}
