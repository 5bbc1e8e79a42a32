//! Beyond the paper: a linear correction of the decoded faces from their acoustic and decoded
//! context.
//!
//! The HMMs see one line of at most 5 faces and a codebook symbol per frame; the correction sees
//! the continuous features of the faces around the current one and the decoded shapes before
//! (and offline after) it, and adds a residual learnt by ridge regression on the training split
//! (`training::refiner`). The residual lives in the first principal components of the training
//! shapes, so it costs 5,000 (real time) to 30,000 (offline) multiply-adds per face. Offline it uses past and future
//! context; in real time only the past, so it adds no latency. Every face from the first voice
//! on is corrected, silent ones too: the features below the silence threshold still tell the
//! mouth opening before a word and closing after it, and leaving pauses alone cost 0.02-0.04 of
//! real-time lip-height r on GRID (`docs/training.md`). Before the first voice a face keeps the
//! closed mouth offline and gets the speaker's mean mouth before speaking in real time.

mod provisional;
mod streaming;

pub use provisional::ProvisionalFaces;
pub use streaming::{RefinerCheckpoint, StreamingRefiner};

use crate::face::{FaceFrame, Source, FRAMES_PER_FACE};
use crate::face::{FaceShape, SHAPE_DIMS};
use crate::features::{FeatureFrame, FEATURE_DIMS};
use crate::kernels::dot;
use serde::{Deserialize, Serialize};

/// Mean feature vector of one face frame (its four acoustic frames).
pub type FaceFeatures = [f32; FEATURE_DIMS];

/// How many faces around the current one a [`Refiner`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefineContext {
    /// Faces before the current one whose features are read.
    pub features_past: u8,
    /// Faces after the current one whose features are read (0 in real time).
    pub features_future: u8,
    /// Decoded faces before the current one that are read.
    pub decoded_past: u8,
    /// Decoded faces after the current one that are read (0 in real time).
    pub decoded_future: u8,
}

impl RefineContext {
    /// Inputs of the linear map: features of every context face, then the projections of every
    /// decoded context face.
    pub fn inputs(&self, components: usize) -> usize {
        (self.features_past as usize + self.features_future as usize + 1) * FEATURE_DIMS
            + (self.decoded_past as usize + self.decoded_future as usize + 1) * components
    }

    /// Whether the context reads nothing after the current face.
    pub fn is_causal(&self) -> bool {
        self.features_future == 0 && self.decoded_future == 0
    }
}

/// A trained correction: `shape += basis^T (W [features..., projections..., 1])`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Refiner {
    /// Context read around each face.
    pub context: RefineContext,
    /// Mean training shape, subtracted before projecting a decoded shape.
    pub mean_shape: FaceShape,
    /// Orthonormal principal directions of the training shapes, `components x SHAPE_DIMS`.
    pub basis: Vec<f32>,
    /// `components x (inputs + 1)`, the last column the bias; inputs in raw units.
    pub weights: Vec<f32>,
    /// The mean residual of the faces before the first voice (`components` long; zero offline,
    /// where those faces keep the closed mouth): the speaker's mouth before speaking.
    pub silence_residual: Vec<f32>,
}

/// Why a refiner is unusable.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RefinerError(pub String);

impl Refiner {
    /// Principal components the residual lives in.
    pub fn components(&self) -> usize {
        self.basis.len() / SHAPE_DIMS
    }

    /// Inputs of the linear map.
    pub fn inputs(&self) -> usize {
        self.context.inputs(self.components())
    }

    /// Checks the table sizes agree and every value is finite.
    pub fn validate(&self) -> Result<(), RefinerError> {
        let k = self.components();
        if k == 0 || k > SHAPE_DIMS || self.basis.len() != k * SHAPE_DIMS {
            return Err(RefinerError(format!(
                "refiner basis has {} values, not 1 to {SHAPE_DIMS} components of {SHAPE_DIMS}",
                self.basis.len()
            )));
        }
        if self.silence_residual.len() != k {
            return Err(RefinerError(format!(
                "refiner silence residual has {} values, expected {k}",
                self.silence_residual.len()
            )));
        }
        if self.weights.len() != k * (self.inputs() + 1) {
            return Err(RefinerError(format!(
                "refiner weights have {} values, expected {}",
                self.weights.len(),
                k * (self.inputs() + 1)
            )));
        }
        let finite = self
            .basis
            .iter()
            .chain(&self.weights)
            .chain(&self.silence_residual)
            .all(|v| v.is_finite())
            && self.mean_shape.is_finite();
        if !finite {
            return Err(RefinerError("refiner has a non-finite value".into()));
        }
        Ok(())
    }

    /// Adds the silence residual to `shape` (a face before the first voice).
    pub fn correct_silence(&self, shape: &mut FaceShape) {
        for (v, direction) in self
            .silence_residual
            .iter()
            .zip(self.basis.chunks_exact(SHAPE_DIMS))
        {
            for (x, b) in shape.xy.iter_mut().zip(direction) {
                *x += v * b;
            }
        }
    }

    /// Coordinates of `shape` along the principal directions, into `out` (`components` long).
    pub fn project(&self, shape: &FaceShape, out: &mut [f32]) {
        let mut centred = [0.0f32; SHAPE_DIMS];
        for ((c, x), m) in centred.iter_mut().zip(&shape.xy).zip(&self.mean_shape.xy) {
            *c = x - m;
        }
        // Four directions at a time: four independent sums, each in the order of `Iterator::sum`
        // (which starts from -0).
        for (out, rows) in out.chunks_mut(4).zip(self.basis.chunks(4 * SHAPE_DIMS)) {
            let mut sums = [-0.0f32; 4];
            // A missing last direction reads zeros into a sum that is not written.
            const NONE: [f32; SHAPE_DIMS] = [0.0; SHAPE_DIMS];
            let rows: [&[f32; SHAPE_DIMS]; 4] = core::array::from_fn(|r| {
                rows.get(r * SHAPE_DIMS..(r + 1) * SHAPE_DIMS)
                    .and_then(|row| row.try_into().ok())
                    .unwrap_or(&NONE)
            });
            for (d, &c) in centred.iter().enumerate() {
                for (sum, row) in sums.iter_mut().zip(rows) {
                    *sum += row[d] * c;
                }
            }
            for (o, sum) in out.iter_mut().zip(sums) {
                *o = sum;
            }
        }
    }

    /// The inputs [`correct`](Self::correct) weighs, in its order, into `out` (`inputs()`
    /// long): the features of every context face, oldest first, then the projections of every
    /// decoded context face. Training fits the weights on exactly this layout.
    pub fn gather_inputs<'a>(
        &self,
        features: impl Fn(isize) -> &'a FaceFeatures,
        projection: impl Fn(isize) -> &'a [f32],
        out: &mut [f32],
    ) {
        for block in self.input_blocks() {
            let x = match block.kind {
                BlockKind::Features => features(block.offset).as_slice(),
                BlockKind::Projection => projection(block.offset),
            };
            out[block.start..block.start + block.len].copy_from_slice(x);
        }
    }

    /// Adds the correction to `shape`. `features(d)` and `projection(d)` give the context face
    /// `d` faces from the current one (negative = before); callers clamp at the ends.
    pub fn correct<'a>(
        &self,
        features: impl Fn(isize) -> &'a FaceFeatures,
        projection: impl Fn(isize) -> &'a [f32],
        shape: &mut FaceShape,
    ) {
        let mut acc = self.bias();
        // Context face by context face, so each one's inputs are fetched once for every output.
        for block in self.input_blocks() {
            let x = match block.kind {
                BlockKind::Features => features(block.offset).as_slice(),
                BlockKind::Projection => projection(block.offset),
            };
            for (a, row) in acc.iter_mut().zip(self.weight_rows()) {
                *a += dot(&row[block.start..block.start + block.len], x);
            }
        }
        self.add_residual(&acc, shape);
    }

    /// The blocks of the map's inputs in their order: the features of every context face,
    /// oldest first, then the projections of every decoded context face.
    pub fn input_blocks(&self) -> impl Iterator<Item = InputBlock> {
        let c = self.context;
        let m = self.components();
        let features = (-(c.features_past as isize)..=c.features_future as isize)
            .map(|offset| (BlockKind::Features, offset, FEATURE_DIMS));
        let projections = (-(c.decoded_past as isize)..=c.decoded_future as isize)
            .map(move |offset| (BlockKind::Projection, offset, m));
        features
            .chain(projections)
            .scan(0, |start, (kind, offset, len)| {
                let block = InputBlock {
                    kind,
                    offset,
                    start: *start,
                    len,
                };
                *start += len;
                Some(block)
            })
    }

    /// What `block`, whose inputs are `x`, adds to each component of the correction, into
    /// `terms` (`components` long): [`correct`](Self::correct) adds exactly these.
    pub fn block_terms(&self, block: InputBlock, x: &[f32], terms: &mut [f32]) {
        for (t, row) in terms.iter_mut().zip(self.weight_rows()) {
            *t = dot(&row[block.start..block.start + block.len], x);
        }
    }

    /// [`correct`](Self::correct) from every block's [`block_terms`](Self::block_terms), block
    /// after block in the order of [`input_blocks`](Self::input_blocks): the same bits.
    pub fn correct_from_terms(&self, terms: &[f32], shape: &mut FaceShape) {
        let mut acc = self.bias();
        for block_terms in terms.chunks_exact(self.components()) {
            for (a, t) in acc.iter_mut().zip(block_terms) {
                *a += t;
            }
        }
        self.add_residual(&acc, shape);
    }

    /// One row of weights per component, the bias last.
    fn weight_rows(&self) -> core::slice::ChunksExact<'_, f32> {
        self.weights.chunks_exact(self.inputs() + 1)
    }

    /// Each component's bias, where its correction starts.
    fn bias(&self) -> [f32; SHAPE_DIMS] {
        let mut acc = [0.0f32; SHAPE_DIMS];
        for (a, row) in acc.iter_mut().zip(self.weight_rows()) {
            *a = row[row.len() - 1];
        }
        acc
    }

    /// Adds the residual whose principal coordinates are `acc` to `shape`.
    fn add_residual(&self, acc: &[f32; SHAPE_DIMS], shape: &mut FaceShape) {
        for (v, direction) in acc.iter().zip(self.basis.chunks_exact(SHAPE_DIMS)) {
            for (x, b) in shape.xy.iter_mut().zip(direction) {
                *x += v * b;
            }
        }
    }
}

/// What a block of a refiner's inputs holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockKind {
    /// The mean features of a context face.
    Features,
    /// The principal coordinates of a decoded context face.
    Projection,
}

/// One context face's inputs of a [`Refiner`]: `len` inputs from `start`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputBlock {
    /// Features or projection.
    pub kind: BlockKind,
    /// The context face, in faces from the current one (negative = before).
    pub offset: isize,
    /// First input of the block.
    pub start: usize,
    /// Inputs in the block.
    pub len: usize,
}

/// Mean features of face frame `j` (acoustic frames `4j..4j+3`); frames past the end repeat the
/// last one.
pub fn face_mean(features: &[FeatureFrame], j: usize) -> FaceFeatures {
    let mut out = [0.0f32; FEATURE_DIMS];
    for k in j * FRAMES_PER_FACE..(j + 1) * FRAMES_PER_FACE {
        let f = features
            .get(k)
            .or(features.last())
            .copied()
            .unwrap_or([0.0; FEATURE_DIMS]);
        for (o, v) in out.iter_mut().zip(f.iter()) {
            *o += v * 0.25;
        }
    }
    out
}

/// [`face_mean`] of each of `faces` face frames.
pub fn face_features(features: &[FeatureFrame], faces: usize) -> Vec<FaceFeatures> {
    (0..faces).map(|j| face_mean(features, j)).collect()
}

/// Whether face `j` is corrected: voice has been heard by then (the context included).
/// Before the first voice the features are normalised by means that have heard only silence
/// (the adaptive mode), so the faces get the constant silence residual instead (zero in the
/// offline refiner).
pub fn heard_voice(sources: &[Source], j: usize, context: &RefineContext) -> bool {
    let b =
        (j + 1 + context.features_future.max(context.decoded_future) as usize).min(sources.len());
    sources[..b].iter().any(|s| *s != Source::Silence)
}

/// The corrected shapes of a whole track: `shapes` decoded (and smoothed) for the face frames
/// whose mean features are `features`, their sources `sources`.
pub fn refine_shapes(
    refiner: &Refiner,
    features: &[FaceFeatures],
    shapes: &[FaceShape],
    sources: &[Source],
) -> Vec<FaceShape> {
    let n = shapes.len().min(features.len()).min(sources.len());
    if n == 0 {
        return shapes.to_vec();
    }
    let m = refiner.components();
    let mut projections = vec![0.0f32; n * m];
    for (p, s) in projections.chunks_exact_mut(m).zip(shapes) {
        refiner.project(s, p);
    }
    let clamp = |j: usize, d: isize| (j as isize + d).clamp(0, n as isize - 1) as usize;
    let mut out = shapes.to_vec();
    for (j, o) in out.iter_mut().enumerate().take(n) {
        if !heard_voice(sources, j, &refiner.context) {
            refiner.correct_silence(o);
            continue;
        }
        refiner.correct(
            |d| &features[clamp(j, d)],
            |d| {
                let k = clamp(j, d);
                &projections[k * m..(k + 1) * m]
            },
            o,
        );
    }
    out
}

/// [`refine_shapes`] applied to a decoded track in place.
pub fn refine_frames(refiner: &Refiner, features: &[FaceFeatures], frames: &mut [FaceFrame]) {
    let shapes: Vec<FaceShape> = frames.iter().map(|f| f.shape).collect();
    let sources: Vec<Source> = frames.iter().map(|f| f.source).collect();
    for (f, s) in frames
        .iter_mut()
        .zip(refine_shapes(refiner, features, &shapes, &sources))
    {
        f.shape = s;
    }
}

/// The refiners a model carries: one for offline synthesis, one for real time (causal).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Refiners {
    /// Used by offline synthesis when its settings ask for refinement.
    pub offline: Option<Refiner>,
    /// Used by the real-time decoder when its options ask for refinement; causal.
    pub realtime: Option<Refiner>,
}

impl Refiners {
    /// Checks both refiners; the real-time one must read no future.
    pub fn validate(&self) -> Result<(), RefinerError> {
        if let Some(r) = &self.offline {
            r.validate()?;
        }
        if let Some(r) = &self.realtime {
            r.validate()?;
            if !r.context.is_causal() {
                return Err(RefinerError(
                    "the real-time refiner reads future faces".into(),
                ));
            }
        }
        Ok(())
    }
}
