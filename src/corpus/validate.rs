//! Listing every problem of a corpus.

use std::path::Path;

use rayon::prelude::*;

use super::index::parse_index;
use super::load::{read_bytes, LengthCheck};
use super::track::parse_track;
use super::{ClipInfo, CorpusError, Problem, ValidationReport, INDEX_FILE};
use crate::audio::decode_file;

/// Checks the corpus in `dir` completely: the index, then every clip's track and audio and
/// their lengths. Returns every problem found, each naming its file and, where it has one, its
/// line. Fails only when `index.csv` cannot be read at all.
pub fn validate_corpus(dir: &Path) -> Result<ValidationReport, CorpusError> {
    let index_path = dir.join(INDEX_FILE);
    let bytes = read_bytes(&index_path)?;
    let parsed = parse_index(&index_path, &bytes);
    let lines = parsed.lines;
    let results: Vec<ClipResult> = parsed
        .clips
        .par_iter()
        .zip(lines.par_iter())
        .map(|(info, &line)| check_clip(dir, &index_path, info, line))
        .collect();
    let mut report = ValidationReport {
        clips: parsed.clips.len(),
        problems: parsed.problems,
        ..ValidationReport::default()
    };
    for result in results {
        report.frames += result.frames;
        report.audio_seconds += result.audio_seconds;
        report.problems.extend(result.problems);
    }
    Ok(report)
}

struct ClipResult {
    frames: usize,
    audio_seconds: f64,
    problems: Vec<Problem>,
}

fn check_clip(dir: &Path, index_path: &Path, info: &ClipInfo, line: u64) -> ClipResult {
    let track_path = dir.join(format!("{}.csv", info.id));
    let wav_path = dir.join(format!("{}.wav", info.id));
    let mut problems = Vec::new();
    let frames = match read_bytes(&track_path) {
        Ok(bytes) => {
            let track = parse_track(&track_path, &bytes);
            problems.extend(track.problems);
            track.header_ok.then_some(track.faces.len())
        }
        Err(e) => {
            problems.push(Problem::new(&track_path, None, error_message(&e)));
            None
        }
    };
    let audio = match decode_file(&wav_path) {
        Ok(a) => Some(a),
        Err(e) => {
            problems.push(Problem::new(&wav_path, None, e.to_string()));
            None
        }
    };
    if let (Some(frames), Some(audio)) = (frames, &audio) {
        let check = LengthCheck {
            info,
            index_file: index_path,
            index_line: Some(line),
            track_file: &track_path,
            wav_file: &wav_path,
        };
        problems.extend(check.problems(frames, audio));
    }
    ClipResult {
        frames: frames.unwrap_or(0),
        audio_seconds: audio.map_or(0.0, |a| a.seconds()),
        problems,
    }
}

fn error_message(e: &CorpusError) -> String {
    match e {
        CorpusError::Io { source, .. } => format!("cannot read: {source}"),
        other => other.to_string(),
    }
}
