//! Writing face tracks: CSV (the corpus columns plus synthesis columns), JSON, and Rhubarb Lip
//! Sync mouth cues (JSON and TSV), and avatar weights (visemes, ARKit blend shapes, VRM).

mod avatar;
mod rhubarb;

#[cfg(not(target_arch = "wasm32"))]
pub use avatar::to_avatar_json;
pub use avatar::{avatar_rig, to_avatar_csv, AvatarKind};

#[cfg(not(target_arch = "wasm32"))]
pub use rhubarb::to_rhubarb_json;
pub use rhubarb::{mouth_cues, to_rhubarb_tsv, MouthCue, RhubarbShape, ShapeStats};

use crate::decoding::{FaceFrame, Source};
use crate::face::{FACE_FPS, SHAPE_POINT_IDS};
#[cfg(not(target_arch = "wasm32"))]
use serde::Serialize;
use std::fmt::Write as _;

/// The CSV header: `frame`, the corpus coordinate columns, then the synthesis columns.
pub fn csv_header() -> String {
    let mut h = String::from("frame");
    for id in SHAPE_POINT_IDS {
        let _ = write!(h, ",x{id},y{id}");
    }
    h.push_str(",time_s,lip_height,lip_width,source,sequence,position,state,log_prob");
    h
}

/// The track as CSV text, one row per 40 ms frame.
pub fn to_csv(frames: &[FaceFrame]) -> String {
    let mut out = csv_header();
    out.push('\n');
    for f in frames {
        let _ = write!(out, "{}", f.index);
        for v in f.shape.xy {
            let _ = write!(out, ",{v:.6}");
        }
        let (seq, pos, state) = match f.source {
            Source::Silence => (String::new(), String::new(), String::new()),
            Source::Sequence { sequence, position } => {
                (sequence.to_string(), position.to_string(), String::new())
            }
            Source::State { state } => (String::new(), String::new(), state.to_string()),
        };
        let _ = writeln!(
            out,
            ",{:.3},{:.6},{:.6},{},{seq},{pos},{state},{:.4}",
            f.index as f64 / FACE_FPS as f64,
            f.shape.lip_height(),
            f.shape.lip_width(),
            f.source.kind(),
            f.log_prob
        );
    }
    out
}

#[cfg(not(target_arch = "wasm32"))]
#[derive(Serialize)]
struct JsonFrame<'a> {
    frame: u64,
    time_s: f64,
    shape: &'a [f32],
    lip_height: f32,
    lip_width: f32,
    source: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    sequence: Option<u16>,
    #[serde(skip_serializing_if = "Option::is_none")]
    position: Option<u8>,
    #[serde(skip_serializing_if = "Option::is_none")]
    state: Option<u16>,
    log_prob: f32,
}

#[cfg(not(target_arch = "wasm32"))]
#[derive(Serialize)]
struct JsonTrack<'a> {
    fps: u32,
    points: &'a [u8],
    frames: Vec<JsonFrame<'a>>,
}

/// The track as JSON: `{ fps, points, frames: [{ frame, time_s, shape, lip_height, ... }] }`.
#[cfg(not(target_arch = "wasm32"))]
pub fn to_json(frames: &[FaceFrame]) -> String {
    let track = JsonTrack {
        fps: FACE_FPS,
        points: &SHAPE_POINT_IDS,
        frames: frames
            .iter()
            .map(|f| {
                let (sequence, position, state) = match f.source {
                    Source::Silence => (None, None, None),
                    Source::Sequence { sequence, position } => {
                        (Some(sequence), Some(position), None)
                    }
                    Source::State { state } => (None, None, Some(state)),
                };
                JsonFrame {
                    frame: f.index,
                    time_s: f.index as f64 / FACE_FPS as f64,
                    shape: &f.shape.xy,
                    lip_height: f.shape.lip_height(),
                    lip_width: f.shape.lip_width(),
                    source: f.source.kind(),
                    sequence,
                    position,
                    state,
                    log_prob: f.log_prob,
                }
            })
            .collect(),
    };
    serde_json::to_string(&track).unwrap_or_default()
}
