//! The trained model: codebooks, face shapes and HMM tables, and its binary file format.
//!
//! [`Model`] is the in-memory form used by the decoders (f32 log tables). [`format`] turns it
//! into the versioned, checksummed `.lsm` file and back.

pub mod format;
mod units;

pub use format::{from_bytes, to_bytes, ModelError, FORMAT_VERSION, MAGIC};
pub use units::{
    subsequence_index, subsequence_span, GroupTable, UnitTables, SEQUENCE_LEN, SUBSEQUENCES,
};

use crate::face::FaceShape;
use crate::features::{FrontEndConfig, StreamPriors, GROUP_DIMS};
use crate::quantise::Codebook;
use crate::refine::{ProvisionalFaces, Refiners};
use serde::{Deserialize, Serialize};

/// Number of acoustic feature groups (and HMMs per unit).
pub const GROUPS: usize = GROUP_DIMS.len();

/// Where the animated shape sits in the face, for renderers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceLayout {
    /// Mean nose tip (iBUG 30) in model coordinates, when the corpus had one.
    pub nose_tip: Option<(f32, f32)>,
    /// Lip height at or below which a mouth counts as closed (protected from smoothing).
    pub closed_lip_height: f32,
}

/// What the model was trained on, for `lipsync inspect`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Free-form description of the corpus (directory name, clip count).
    pub corpus: String,
    /// Training settings, as JSON text.
    pub settings_json: String,
    /// Voiced face frames used.
    pub voiced_frames: u64,
    /// Five-frame windows available for sequence training.
    pub windows: u64,
}

/// A trained lip-sync model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Front end the model was trained with; synthesis must use the same.
    pub frontend: FrontEndConfig,
    /// One codebook per feature group.
    pub codebooks: Vec<Codebook>,
    /// Face-state shapes (the paper's 16).
    pub states: Vec<FaceShape>,
    /// Each sequence's five representative face shapes (the paper's 128).
    pub sequences: Vec<[FaceShape; SEQUENCE_LEN]>,
    /// The closed-mouth shape used for silent frames.
    pub silence_shape: FaceShape,
    /// Rendering hints.
    pub layout: FaceLayout,
    /// HMM tables of all units: the states first, then 15 sub-sequences per sequence.
    pub units: UnitTables,
    /// Training provenance.
    pub provenance: Provenance,
    /// Beyond the paper: linear corrections of the decoded faces from their context (none in a
    /// model trained with the paper's settings).
    pub refiners: Refiners,
    /// Beyond the paper: what a live stream assumes before it has heard speech (format 3;
    /// `None` in older files, whose live streams learn their means from the first frames).
    pub priors: Option<StreamPriors>,
    /// Beyond the paper: provisional faces every 10 ms between the real-time decisions (format
    /// 3; `None` in older files and with `--no-refine`: decisions only).
    pub provisional: Option<ProvisionalFaces>,
}

impl Model {
    /// Unit index of face state `state`.
    pub fn state_unit(&self, state: usize) -> usize {
        state
    }

    /// Unit index of sub-sequence (`start`, `len`) (0-based start) of sequence `seq`.
    pub fn sequence_unit(&self, seq: usize, start: usize, len: usize) -> usize {
        self.states.len() + seq * SUBSEQUENCES + subsequence_index(start, len)
    }

    /// Checks the internal consistency of a model (sizes agree everywhere).
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |what: String| Err(ModelError::Inconsistent(what));
        if self.codebooks.len() != GROUPS {
            return bad(format!(
                "{} codebooks, expected {GROUPS}",
                self.codebooks.len()
            ));
        }
        for (g, cb) in self.codebooks.iter().enumerate() {
            if cb.dims != GROUP_DIMS[g] || cb.is_empty() || cb.len() > 256 {
                return bad(format!(
                    "codebook {g}: {} centroids of dimension {} (expected dimension {}, 1..=256 centroids)",
                    cb.len(),
                    cb.dims,
                    GROUP_DIMS[g]
                ));
            }
            if cb.centroids.len() != cb.len() * cb.dims
                || cb.centroids.iter().any(|v| !v.is_finite())
            {
                return bad(format!(
                    "codebook {g} has a ragged or non-finite centroid table"
                ));
            }
        }
        if self.states.is_empty() {
            return bad("no face states".into());
        }
        let units = self.states.len() + self.sequences.len() * SUBSEQUENCES;
        if self.units.groups.len() != GROUPS {
            return bad(format!(
                "{} HMM groups, expected {GROUPS}",
                self.units.groups.len()
            ));
        }
        for (g, table) in self.units.groups.iter().enumerate() {
            if table.symbols != self.codebooks[g].len() {
                return bad(format!(
                    "group {g}: HMMs have {} symbols but the codebook has {}",
                    table.symbols,
                    self.codebooks[g].len()
                ));
            }
            table
                .check(units)
                .map_err(|e| ModelError::Inconsistent(format!("group {g}: {e}")))?;
        }
        let shapes_finite = self.states.iter().all(FaceShape::is_finite)
            && self.sequences.iter().flatten().all(FaceShape::is_finite)
            && self.silence_shape.is_finite();
        if !shapes_finite {
            return bad("a face shape has a non-finite coordinate".into());
        }
        if let Some(p) = &self.priors {
            p.validate()
                .map_err(|e| ModelError::Inconsistent(format!("stream priors: {e}")))?;
        }
        if let Some(p) = &self.provisional {
            p.validate()
                .map_err(|e| ModelError::Inconsistent(format!("provisional faces: {}", e.0)))?;
        }
        self.refiners
            .validate()
            .map_err(|e| ModelError::Inconsistent(e.0))
    }
}
