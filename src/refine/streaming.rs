//! The causal refiner of the real-time decoder: ring buffers of the last faces, allocated once.

use super::{BlockKind, FaceFeatures, Refiner};
use crate::face::Source;
use crate::face::{FaceShape, SHAPE_DIMS};
use crate::features::FEATURE_DIMS;

/// What [`StreamingRefiner::push`] changes, to undo a push ([`StreamingRefiner::rewind`]).
#[derive(Clone, Copy, Debug)]
pub struct RefinerCheckpoint {
    pushed: usize,
    heard_voice: bool,
    features: FaceFeatures,
    projection: [f32; SHAPE_DIMS],
}

/// Keeps the context a causal [`Refiner`] reads and corrects one face at a time.
#[derive(Clone, Debug)]
pub struct StreamingRefiner {
    refiner: Refiner,
    features: Vec<FaceFeatures>,
    projections: Vec<f32>,
    /// Faces pushed since the last reset (the ring holds the last `len` of them).
    pushed: usize,
    /// Whether a face since the last reset was not silence.
    heard_voice: bool,
    /// Every input block's terms of the last correction ([`Refiner::block_terms`]).
    terms: Vec<f32>,
    /// The face (number since the reset) whose past context `terms` hold: pushing it again
    /// after a [`rewind`](Self::rewind) recomputes only the current face's terms.
    terms_face: Option<usize>,
}

impl StreamingRefiner {
    /// A streaming refiner; `None` when `refiner` reads future faces.
    pub fn new(refiner: Refiner) -> Option<Self> {
        if !refiner.context.is_causal() {
            return None;
        }
        let f = refiner.context.features_past as usize + 1;
        let p = refiner.context.decoded_past as usize + 1;
        let m = refiner.components();
        let blocks = refiner.input_blocks().count();
        Some(Self {
            features: vec![[0.0; FEATURE_DIMS]; f],
            projections: vec![0.0; p * m],
            refiner,
            pushed: 0,
            heard_voice: false,
            terms: vec![0.0; blocks * m],
            terms_face: None,
        })
    }

    /// Forgets every face seen.
    pub fn reset(&mut self) {
        self.pushed = 0;
        self.heard_voice = false;
        self.terms_face = None;
    }

    /// The state the next [`push`](Self::push) would change. Allocates nothing.
    pub fn checkpoint(&self) -> RefinerCheckpoint {
        let m = self.refiner.components();
        let slot = self.pushed;
        let p = slot % (self.projections.len() / m);
        let mut projection = [0.0; SHAPE_DIMS];
        projection[..m].copy_from_slice(&self.projections[p * m..(p + 1) * m]);
        RefinerCheckpoint {
            pushed: slot,
            heard_voice: self.heard_voice,
            features: self.features[slot % self.features.len()],
            projection,
        }
    }

    /// Undoes the pushes since `checkpoint` was taken (one at most: a push overwrites one slot).
    /// The context before the face is untouched, so pushing the face again reuses its terms.
    pub fn rewind(&mut self, checkpoint: RefinerCheckpoint) {
        let m = self.refiner.components();
        let slot = checkpoint.pushed;
        let p = slot % (self.projections.len() / m);
        let f_len = self.features.len();
        self.features[slot % f_len] = checkpoint.features;
        self.projections[p * m..(p + 1) * m].copy_from_slice(&checkpoint.projection[..m]);
        self.pushed = slot;
        self.heard_voice = checkpoint.heard_voice;
    }

    /// Records face `features` and its decoded `shape`, then corrects `shape` in place (see
    /// [`super::heard_voice`]). Allocates nothing.
    pub fn push(&mut self, features: &FaceFeatures, source: Source, shape: &mut FaceShape) {
        let m = self.refiner.components();
        let f_len = self.features.len();
        let p_len = self.projections.len() / m;
        let slot = self.pushed;
        self.features[slot % f_len] = *features;
        let p = slot % p_len;
        self.refiner
            .project(shape, &mut self.projections[p * m..(p + 1) * m]);
        self.pushed += 1;
        self.heard_voice |= source != Source::Silence;
        if !self.heard_voice {
            self.refiner.correct_silence(shape);
            return;
        }
        // Before the context has filled, the oldest face stands in for the missing ones, as
        // the offline refiner clamps at the start of a track.
        let age = |d: isize| ((-d) as usize).min(slot);
        let back = |d: isize, len: usize| -> usize { (slot - age(d)) % len };
        // A face pushed again (a tentative decision, then the decision) has the same past
        // context: only the blocks that read the current face change (all of them for the
        // first face, whose missing context is itself).
        let reuse_past = self.terms_face == Some(slot);
        self.terms_face = Some(slot);
        let Self {
            features,
            projections,
            refiner,
            terms,
            ..
        } = self;
        for (block, terms) in refiner.input_blocks().zip(terms.chunks_exact_mut(m)) {
            if reuse_past && age(block.offset) > 0 {
                continue;
            }
            let x = match block.kind {
                BlockKind::Features => features[back(block.offset, f_len)].as_slice(),
                BlockKind::Projection => {
                    let k = back(block.offset, p_len);
                    &projections[k * m..(k + 1) * m]
                }
            };
            refiner.block_terms(block, x, terms);
        }
        refiner.correct_from_terms(terms, shape);
    }
}
