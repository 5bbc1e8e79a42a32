//! The error type of corpus reading.

use std::path::PathBuf;

use super::Problem;
use crate::audio::AudioError;

/// Why a corpus or a clip could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CorpusError {
    /// A file or directory could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The content breaks the corpus format; the problem names file and line.
    #[error("{0}")]
    Invalid(Problem),
    /// A clip's audio could not be decoded.
    #[error("{}: {source}", path.display())]
    Audio {
        /// The audio file.
        path: PathBuf,
        /// What the decoder reported.
        source: AudioError,
    },
}
