//! Reading and validating a training corpus: clips of audio with a 25 fps face-shape track.
//!
//! A corpus is a directory holding `index.csv` and, per clip, `<id>.wav` and `<id>.csv`. The
//! format is specified in `docs/corpus-format.md`. [`open_corpus`] reads the index,
//! [`load_clip`] / [`load_all`] load clips, and [`validate_corpus`] lists every problem with its
//! file and line instead of stopping at the first.
//!
//! The data types are plain and available on every target; reading files is native only.

use std::fmt;
use std::path::PathBuf;

use crate::audio::Audio;
use crate::face::FaceShape;

#[cfg(not(target_arch = "wasm32"))]
mod error;
#[cfg(not(target_arch = "wasm32"))]
mod index;
#[cfg(not(target_arch = "wasm32"))]
mod load;
#[cfg(not(target_arch = "wasm32"))]
mod track;
#[cfg(not(target_arch = "wasm32"))]
mod validate;

#[cfg(not(target_arch = "wasm32"))]
pub use error::CorpusError;
#[cfg(not(target_arch = "wasm32"))]
pub use load::{load_all, load_clip, open_corpus};
#[cfg(not(target_arch = "wasm32"))]
pub use track::coordinate_columns;
#[cfg(not(target_arch = "wasm32"))]
pub use validate::validate_corpus;

/// Name of the index file inside a corpus directory.
pub const INDEX_FILE: &str = "index.csv";

/// Columns `index.csv` must have (any order; more are allowed).
pub const INDEX_COLUMNS: [&str; 6] = ["id", "speaker", "language", "text", "seconds", "split"];

/// Largest allowed difference between the face-track length and the audio length, in frames.
pub const MAX_FRAME_COUNT_MISMATCH: f64 = 1.0;

/// Which part of the corpus a clip belongs to. Fixed by the importer, never by results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Split {
    /// Used for training.
    Train,
    /// Held out for evaluation.
    Test,
}

impl Split {
    /// The spelling used in `index.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }

    /// Parses the `index.csv` spelling (`train` or `test`).
    pub fn parse(text: &str) -> Option<Split> {
        match text {
            "train" => Some(Split::Train),
            "test" => Some(Split::Test),
            _ => None,
        }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One row of `index.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipInfo {
    /// Clip id; the files are `<id>.wav` and `<id>.csv`.
    pub id: String,
    /// Speaker id.
    pub speaker: String,
    /// BCP-47-style language code (`en`, `de`, `fr`, `cmn`, ...).
    pub language: String,
    /// What is said (may be empty).
    pub text: String,
    /// Length of the audio in seconds, as stated by the index.
    pub seconds: f32,
    /// Training or held-out clip.
    pub split: Split,
}

/// An opened corpus: its directory and its validated index.
#[derive(Clone, Debug, PartialEq)]
pub struct Corpus {
    /// The corpus directory.
    pub root: PathBuf,
    /// The clips in index order.
    pub clips: Vec<ClipInfo>,
}

impl Corpus {
    /// Path of a clip's audio file.
    pub fn wav_path(&self, info: &ClipInfo) -> PathBuf {
        self.root.join(format!("{}.wav", info.id))
    }

    /// Path of a clip's face-track file.
    pub fn track_path(&self, info: &ClipInfo) -> PathBuf {
        self.root.join(format!("{}.csv", info.id))
    }

    /// The clips of one split, in index order.
    pub fn clips_in(&self, split: Split) -> impl Iterator<Item = &ClipInfo> {
        self.clips.iter().filter(move |c| c.split == split)
    }
}

/// A loaded clip: audio plus one face shape per 25 fps frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// The index row.
    pub info: ClipInfo,
    /// Mono audio.
    pub audio: Audio,
    /// Face shape of frame k, covering audio `[40k, 40k + 40)` ms.
    pub faces: Vec<FaceShape>,
    /// `found[k]` is false when the tracker lost the face in frame k and the shape was filled
    /// in by the importer (all true when the track has no `found` column).
    pub found: Vec<bool>,
    /// Nose tip (iBUG 30) per frame, when the track has `x30,y30`.
    pub nose_tip: Option<Vec<(f32, f32)>>,
}

/// One thing wrong with a corpus, located by file and (when it applies) line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// The file at fault.
    pub file: PathBuf,
    /// 1-based line in that file (the header is line 1), if the problem has one.
    pub line: Option<u64>,
    /// What is wrong, in words.
    pub message: String,
}

impl Problem {
    /// A problem in `file`, at `line` if it has one.
    pub fn new(file: impl Into<PathBuf>, line: Option<u64>, message: String) -> Self {
        Self {
            file: file.into(),
            line,
            message,
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{}: {}", self.file.display(), line, self.message),
            None => write!(f, "{}: {}", self.file.display(), self.message),
        }
    }
}

/// Everything [`validate_corpus`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ValidationReport {
    /// Clips listed in the index.
    pub clips: usize,
    /// Face frames read across all clips.
    pub frames: usize,
    /// Seconds of audio decoded across all clips.
    pub audio_seconds: f64,
    /// Every problem, index first, then clips in index order.
    pub problems: Vec<Problem>,
}

impl ValidationReport {
    /// True when no problem was found.
    pub fn is_valid(&self) -> bool {
        self.problems.is_empty()
    }
}
