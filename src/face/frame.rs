//! One decoded face frame and where it came from, shared by decoding, smoothing and refinement.

use super::FaceShape;
use serde::{Deserialize, Serialize};

/// Acoustic frames per face frame (10 ms frames, 40 ms faces).
pub const FRAMES_PER_FACE: usize = 4;

/// Which model produced a face frame (the symbols of the paper's Figure 3B).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Source {
    /// A silent frame: the closed-mouth shape.
    Silence,
    /// Frame `position` (0-based) of face sequence `sequence`.
    Sequence {
        /// Sequence number.
        sequence: u16,
        /// Position inside the sequence, 0..5.
        position: u8,
    },
    /// Face state `state`.
    State {
        /// State number.
        state: u16,
    },
}

impl Source {
    /// Short name: `silence`, `sequence` or `state`.
    pub fn kind(&self) -> &'static str {
        match self {
            Source::Silence => "silence",
            Source::Sequence { .. } => "sequence",
            Source::State { .. } => "state",
        }
    }
}

/// One synthesised face frame (40 ms).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceFrame {
    /// Frame number; the frame covers audio `[40 * index, 40 * index + 40)` ms.
    pub index: u64,
    /// The face shape after smoothing.
    pub shape: FaceShape,
    /// Where the shape came from.
    pub source: Source,
    /// Log-probability of the line that produced the frame, divided by the line's length
    /// (0 for silent frames).
    pub log_prob: f32,
}
