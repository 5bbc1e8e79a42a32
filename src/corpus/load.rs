//! Opening a corpus and loading its clips.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::index::parse_index;
use super::track::parse_track;
use super::MAX_FRAME_COUNT_MISMATCH;
use super::{Clip, ClipInfo, Corpus, CorpusError, Problem, Split, INDEX_FILE};
use crate::audio::{decode_file, Audio};
use crate::face::FACE_FPS;

pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, CorpusError> {
    std::fs::read(path).map_err(|source| CorpusError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads and validates `index.csv` of the corpus in `dir`. Any problem in the index is an error
/// naming its line; the clips themselves are not opened (see [`load_clip`]).
pub fn open_corpus(dir: &Path) -> Result<Corpus, CorpusError> {
    let index_path = dir.join(INDEX_FILE);
    let bytes = read_bytes(&index_path)?;
    let parsed = parse_index(&index_path, &bytes);
    if let Some(first) = parsed.problems.into_iter().next() {
        return Err(CorpusError::Invalid(first));
    }
    Ok(Corpus {
        root: dir.to_path_buf(),
        clips: parsed.clips,
    })
}

/// Loads one clip: decodes its audio and reads its face track. Fails on the first problem,
/// which names the file and line; [`super::validate_corpus`] lists all of them instead.
pub fn load_clip(corpus: &Corpus, info: &ClipInfo) -> Result<Clip, CorpusError> {
    let track_path = corpus.track_path(info);
    let wav_path = corpus.wav_path(info);
    let track = parse_track(&track_path, &read_bytes(&track_path)?);
    if let Some(first) = track.problems.into_iter().next() {
        return Err(CorpusError::Invalid(first));
    }
    let audio = decode_file(&wav_path).map_err(|source| CorpusError::Audio {
        path: wav_path.clone(),
        source,
    })?;
    let index_path = corpus.root.join(INDEX_FILE);
    let lengths = LengthCheck {
        info,
        index_file: &index_path,
        index_line: None,
        track_file: &track_path,
        wav_file: &wav_path,
    };
    if let Some(first) = lengths
        .problems(track.faces.len(), &audio)
        .into_iter()
        .next()
    {
        return Err(CorpusError::Invalid(first));
    }
    Ok(Clip {
        info: info.clone(),
        audio,
        faces: track.faces,
        found: track.found,
        nose_tip: track.nose_tip,
    })
}

/// Loads every clip of `split` (all clips when `None`) in parallel, returned in index order.
/// `progress(done, total)` is called after each clip, from worker threads. On failure the
/// error of the first failing clip in index order is returned, whatever the thread timing.
pub fn load_all(
    corpus: &Corpus,
    split: Option<Split>,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Vec<Clip>, CorpusError> {
    let selected: Vec<&ClipInfo> = corpus
        .clips
        .iter()
        .filter(|c| split.is_none_or(|s| c.split == s))
        .collect();
    let total = selected.len();
    let done = AtomicUsize::new(0);
    let results: Vec<Result<Clip, CorpusError>> = selected
        .par_iter()
        .map(|info| {
            let result = load_clip(corpus, info);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            result
        })
        .collect();
    results.into_iter().collect()
}

/// Checks that the face track, the audio and the index agree about a clip's length.
pub(crate) struct LengthCheck<'a> {
    pub info: &'a ClipInfo,
    pub index_file: &'a Path,
    pub index_line: Option<u64>,
    pub track_file: &'a Path,
    pub wav_file: &'a Path,
}

impl LengthCheck<'_> {
    pub(crate) fn problems(&self, frames: usize, audio: &Audio) -> Vec<Problem> {
        let mut out = Vec::new();
        let audio_seconds = audio.seconds();
        let audio_frames = audio_seconds * f64::from(FACE_FPS);
        if (frames as f64 - audio_frames).abs() > MAX_FRAME_COUNT_MISMATCH {
            out.push(Problem::new(
                self.track_file,
                None,
                format!(
                    "{frames} face frames, but {} holds {audio_seconds:.3} s of audio, \
                     which is {audio_frames:.1} frames at {FACE_FPS} fps (more than one frame apart)",
                    file_name(self.wav_file)
                ),
            ));
        }
        let frame_seconds = 1.0 / f64::from(FACE_FPS);
        if (f64::from(self.info.seconds) - audio_seconds).abs() > frame_seconds {
            out.push(Problem::new(
                self.index_file,
                self.index_line,
                format!(
                    "clip {}: seconds is {} but {} holds {audio_seconds:.3} s",
                    self.info.id,
                    self.info.seconds,
                    file_name(self.wav_file)
                ),
            ));
        }
        out
    }
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(PathBuf::from)
        .unwrap_or_else(|| path.to_path_buf())
        .display()
        .to_string()
}
