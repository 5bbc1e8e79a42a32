//! Decoding acoustic symbols into face shapes (section 3.4 of the paper).
//!
//! [`process_path`] holds the paper's per-line decision (ProcessPath, with its swapped assignment
//! fixed); [`search`] chooses how a sound segment is split into lines: the paper's bounded level
//! building or an exact dynamic programme; [`realtime`] runs one line of one frame every 40 ms;
//! [`offline`] runs a whole recording.

pub mod fine;
mod memo;
pub mod offline;
pub mod process_path;
pub mod realtime;
pub mod search;

pub use crate::face::{FaceFrame, Source, FRAMES_PER_FACE};
use serde::{Deserialize, Serialize};

pub use fine::{FaceKind, LiveFace, ProvisionalInputs};
pub use offline::{synthesize, synthesize_with_progress, SynthError, Track};
pub use process_path::{LineChoice, Prev};
pub use realtime::{
    run_realtime, run_realtime_with_features, RealtimeDecoder, RealtimeOptions, RealtimeSynth,
};

/// How face states compete on lines longer than one frame (an open point of the paper).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StateLines {
    /// The state HMM is scored on the whole window; the state is held for the line's frames.
    Held,
    /// Face states compete only on one-frame lines.
    SingleFrameOnly,
}

/// Which search splits sound segments into lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SearchKind {
    /// The paper: at most `max_levels` lines per part, long segments cut into parts of
    /// `part_frames`, the best path of each part committed before the next.
    Paper,
    /// Exact dynamic programming over (frame, PrevS, PrevT) for the whole segment.
    Exact,
}

/// Decoder settings; defaults are the paper's offline values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecodeSettings {
    /// Longest line in face frames (the paper's search range R, at most 5).
    pub search_range: usize,
    /// Lines per part in the paper's search.
    pub max_levels: usize,
    /// Part length in face frames for the paper's search.
    pub part_frames: usize,
    /// Paper or exact search.
    pub search: SearchKind,
    /// Face states on long lines.
    pub state_lines: StateLines,
    /// A face frame is voiced when at least this many of its 4 acoustic frames are.
    pub voiced_min: usize,
    /// Beyond the paper: silent runs of at most this many face frames with voice on both sides
    /// are decoded as voice (stop closures and weak consonants inside words); 0 = the paper.
    pub bridge_faces: usize,
    /// Beyond the paper: the voicing decision uses the silence threshold moved by this many dB
    /// (negative = quieter frames count as voice); 0 = the paper.
    pub threshold_offset_db: f32,
    /// Beyond the paper: output the posterior-weighted mean shape of a line's candidates with
    /// this temperature (nats per acoustic frame) instead of the winner's shape. `None` = paper.
    pub soft_temperature: Option<f32>,
    /// Beyond the paper: correct the smoothed faces with the model's offline refiner
    /// (`crate::refine`), when it has one; `false` = the paper.
    pub refine: bool,
}

impl Default for DecodeSettings {
    fn default() -> Self {
        Self {
            search_range: 5,
            max_levels: 10,
            part_frames: 10,
            search: SearchKind::Exact,
            state_lines: StateLines::Held,
            voiced_min: 2,
            bridge_faces: 0,
            threshold_offset_db: 0.0,
            soft_temperature: None,
            refine: false,
        }
    }
}

/// Beyond the paper: acoustic frames per face frame that make it voiced in the product's
/// default voicing (the paper: 2 of 4, [`DecodeSettings::default`]).
pub const DEFAULT_VOICED_MIN: usize = 1;

/// Beyond the paper: longest silent gap inside speech, in face frames, that the product's offline
/// default decodes as voice (320 ms; the paper: none).
pub const DEFAULT_BRIDGE_FACES: usize = 8;

/// Beyond the paper: silent faces after voice that the product's real-time default still decodes
/// as voice (80 ms; the paper: none), see [`RealtimeOptions::hangover_faces`].
pub const DEFAULT_HANGOVER_FACES: usize = 2;

impl DecodeSettings {
    /// What the command line, `lipsync eval` and the web app use unless told otherwise: the
    /// exact search with soft output and the voicing that measured best (`docs/training.md`).
    /// `DecodeSettings::paper()` and [`DecodeSettings::default`] keep the paper's values.
    pub fn recommended() -> Self {
        Self {
            voiced_min: DEFAULT_VOICED_MIN,
            bridge_faces: DEFAULT_BRIDGE_FACES,
            soft_temperature: Some(DEFAULT_SOFT_TEMPERATURE),
            refine: true,
            ..Self::default()
        }
    }

    /// The paper's settings with its bounded search.
    pub fn paper() -> Self {
        Self {
            search: SearchKind::Paper,
            ..Self::default()
        }
    }
}

/// Soft-output temperature used by the command line and the web app unless told otherwise.
pub const DEFAULT_SOFT_TEMPERATURE: f32 = 0.3;
