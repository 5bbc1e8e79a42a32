//! Offline synthesis of a whole recording.

use super::process_path::{soft_shapes, Prev};
use super::search::search_segment;
use super::{DecodeSettings, FaceFrame, Source, FRAMES_PER_FACE};
use crate::face::FaceShape;
use crate::features::{self, Analysis, FeatureError, FeatureFrame, GROUP_DIMS, GROUP_OFFSETS};
use crate::model::Model;
use crate::quantise::LaneCodebook;
use crate::smoothing::{smooth_offline, SmoothingSettings};
use thiserror::Error;

/// Why synthesis failed.
#[derive(Debug, Error)]
pub enum SynthError {
    /// The audio could not be analysed.
    #[error("audio analysis failed: {0}")]
    Features(#[from] FeatureError),
    /// The input has no complete acoustic frame.
    #[error("the audio is too short to synthesise ({samples} samples at {sample_rate} Hz; at least 40 ms needed)")]
    TooShort {
        /// Samples given.
        samples: usize,
        /// Their rate.
        sample_rate: u32,
    },
}

/// A synthesised face track.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// One frame per 40 ms.
    pub frames: Vec<FaceFrame>,
    /// The shapes before smoothing (for the paper's Figure 3B).
    pub unsmoothed: Vec<FaceShape>,
    /// The silence threshold used (log energy).
    pub threshold: f32,
}

/// Quantises one feature frame with the model's five codebooks.
#[inline]
pub fn encode(model: &Model, frame: &FeatureFrame) -> [u8; 5] {
    let mut out = [0u8; 5];
    for (g, o) in out.iter_mut().enumerate() {
        let a = GROUP_OFFSETS[g];
        *o = model.codebooks[g].encode(&frame[a..a + GROUP_DIMS[g]]);
    }
    out
}

/// [`encode`] on the model's codebooks laid out for speed ([`LaneCodebook`]): the same symbols.
#[derive(Clone, Debug)]
pub struct FrameEncoder {
    codebooks: Vec<LaneCodebook>,
}

impl FrameEncoder {
    /// The encoder of `model`'s codebooks.
    pub fn new(model: &Model) -> Self {
        Self {
            codebooks: model.codebooks.iter().map(LaneCodebook::new).collect(),
        }
    }

    /// [`encode`] of `frame`.
    #[inline]
    pub fn encode(&self, frame: &FeatureFrame) -> [u8; 5] {
        let mut out = [0u8; 5];
        for ((o, codebook), (a, dims)) in out
            .iter_mut()
            .zip(&self.codebooks)
            .zip(GROUP_OFFSETS.into_iter().zip(GROUP_DIMS))
        {
            *o = codebook.encode(&frame[a..a + dims]);
        }
        out
    }
}

/// Voiced flag of every face frame: at least `voiced_min` of its acoustic frames are voiced.
pub fn face_voicing(voiced: &[bool], faces: usize, voiced_min: usize) -> Vec<bool> {
    (0..faces)
        .map(|j| {
            let a = (j * FRAMES_PER_FACE).min(voiced.len());
            let b = ((j + 1) * FRAMES_PER_FACE).min(voiced.len());
            voiced[a..b].iter().filter(|&&v| v).count() >= voiced_min.max(1)
        })
        .collect()
}

/// Marks as voiced every silent run of at most `max_gap` face frames that has voiced frames on
/// both sides.
pub fn bridge_silent_gaps(voiced: &mut [bool], max_gap: usize) {
    if max_gap == 0 {
        return;
    }
    let mut j = 0;
    while j < voiced.len() {
        if voiced[j] {
            j += 1;
            continue;
        }
        let start = j;
        while j < voiced.len() && !voiced[j] {
            j += 1;
        }
        if start > 0 && j < voiced.len() && j - start <= max_gap {
            voiced[start..j].iter_mut().for_each(|v| *v = true);
        }
    }
}

/// Decodes quantised symbols (4 per face frame) into unsmoothed frames, segment by segment.
pub fn decode_symbols(
    model: &Model,
    settings: &DecodeSettings,
    symbols: &[[u8; 5]],
    voiced_faces: &[bool],
    progress: &mut dyn FnMut(f32),
) -> Vec<FaceFrame> {
    let faces = voiced_faces.len().min(symbols.len() / FRAMES_PER_FACE);
    let mut frames: Vec<FaceFrame> = (0..faces)
        .map(|j| FaceFrame {
            index: j as u64,
            shape: model.silence_shape,
            source: Source::Silence,
            log_prob: 0.0,
        })
        .collect();
    let mut j = 0;
    while j < faces {
        if !voiced_faces[j] {
            j += 1;
            continue;
        }
        let start = j;
        while j < faces && voiced_faces[j] {
            j += 1;
        }
        let obs = &symbols[start * FRAMES_PER_FACE..j * FRAMES_PER_FACE];
        let mut prev = Prev::Silent;
        for line in search_segment(model, settings, obs, Prev::Silent) {
            let per_frame = line.choice.score / line.len as f32;
            let mut soft = [FaceShape::default(); crate::model::SEQUENCE_LEN];
            if let Some(t) = settings.soft_temperature {
                let a = line.start * FRAMES_PER_FACE;
                let window = &obs[a..a + line.len * FRAMES_PER_FACE];
                soft_shapes(model, settings, prev, window, line.len, t, &mut soft);
            }
            prev = line.choice.next;
            for k in 0..line.len {
                let (shape, source) = match line.choice.next {
                    Prev::Sequence { seq, end } => {
                        let pos = end as usize - line.len + k;
                        (
                            model.sequences[seq as usize][pos],
                            Source::Sequence {
                                sequence: seq,
                                position: pos as u8,
                            },
                        )
                    }
                    Prev::State(n) => (model.states[n as usize], Source::State { state: n }),
                    Prev::Silent => (model.silence_shape, Source::Silence),
                };
                let f = &mut frames[start + line.start + k];
                f.shape = if settings.soft_temperature.is_some() {
                    soft[k]
                } else {
                    shape
                };
                f.source = source;
                f.log_prob = per_frame;
            }
        }
        progress(j as f32 / faces.max(1) as f32);
    }
    frames
}

/// Synthesises the face track of `samples` (mono, `sample_rate` Hz).
pub fn synthesize(
    model: &Model,
    samples: &[f32],
    sample_rate: u32,
    decode: &DecodeSettings,
    smoothing: &SmoothingSettings,
) -> Result<Track, SynthError> {
    synthesize_with_progress(model, samples, sample_rate, decode, smoothing, &mut |_| {})
}

/// The quantised symbols of an analysis, padded with its last frame to whole face frames.
pub fn face_symbols(model: &Model, analysis: &Analysis) -> Vec<[u8; 5]> {
    let mut symbols: Vec<[u8; 5]> = analysis.features.iter().map(|f| encode(model, f)).collect();
    let faces = symbols.len().div_ceil(FRAMES_PER_FACE);
    if let Some(&last) = symbols.last() {
        symbols.resize(faces * FRAMES_PER_FACE, last);
    }
    symbols
}

/// Which of `faces` face frames the decoder treats as voiced under `decode`: the silence
/// threshold (moved by `threshold_offset_db`), `voiced_min` of 4 frames, short gaps bridged.
pub fn voiced_faces(analysis: &Analysis, faces: usize, decode: &DecodeSettings) -> Vec<bool> {
    let mut voiced = if decode.threshold_offset_db == 0.0 {
        face_voicing(&analysis.voiced, faces, decode.voiced_min)
    } else {
        let threshold = analysis.threshold + features::db_to_log_energy(decode.threshold_offset_db);
        let frames: Vec<bool> = analysis.raw.iter().map(|f| f[0] >= threshold).collect();
        face_voicing(&frames, faces, decode.voiced_min)
    };
    bridge_silent_gaps(&mut voiced, decode.bridge_faces);
    voiced
}

/// [`synthesize`], calling `progress` with the fraction of frames decoded after each segment.
pub fn synthesize_with_progress(
    model: &Model,
    samples: &[f32],
    sample_rate: u32,
    decode: &DecodeSettings,
    smoothing: &SmoothingSettings,
    progress: &mut dyn FnMut(f32),
) -> Result<Track, SynthError> {
    let analysis = features::analyse(samples, sample_rate, &model.frontend)?;
    if analysis.features.is_empty() {
        return Err(SynthError::TooShort {
            samples: samples.len(),
            sample_rate,
        });
    }
    let symbols = face_symbols(model, &analysis);
    let voiced_faces = voiced_faces(&analysis, symbols.len() / FRAMES_PER_FACE, decode);
    let mut frames = decode_symbols(model, decode, &symbols, &voiced_faces, progress);
    let unsmoothed: Vec<FaceShape> = frames.iter().map(|f| f.shape).collect();
    let sources: Vec<Source> = frames.iter().map(|f| f.source).collect();
    let smoothed = smooth_offline(
        &unsmoothed,
        &sources,
        smoothing,
        model.layout.closed_lip_height,
    );
    for (f, s) in frames.iter_mut().zip(smoothed) {
        f.shape = s;
    }
    if let (true, Some(refiner)) = (decode.refine, &model.refiners.offline) {
        let features = crate::refine::face_features(&analysis.features, frames.len());
        crate::refine::refine_frames(refiner, &features, &mut frames);
    }
    Ok(Track {
        frames,
        unsmoothed,
        threshold: analysis.threshold,
    })
}

#[cfg(test)]
mod tests {
    use super::bridge_silent_gaps;

    fn bridged(pattern: &str, max_gap: usize) -> String {
        let mut v: Vec<bool> = pattern.chars().map(|c| c == 'v').collect();
        bridge_silent_gaps(&mut v, max_gap);
        v.iter().map(|&b| if b { 'v' } else { '.' }).collect()
    }

    #[test]
    fn short_gaps_inside_speech_become_voice() {
        assert_eq!(bridged("vv..vv...v", 2), "vvvvvv...v");
        assert_eq!(bridged("vv..vv...v", 3), "vvvvvvvvvv");
    }

    #[test]
    fn leading_and_trailing_silence_and_long_pauses_stay_silent() {
        assert_eq!(bridged("..vv..", 8), "..vv..");
        assert_eq!(bridged("v.........v", 8), "v.........v");
        assert_eq!(bridged("v.v", 0), "v.v");
        assert_eq!(bridged("", 8), "");
    }
}
