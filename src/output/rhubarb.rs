//! Rhubarb Lip Sync mouth cues (shapes A-H and X) derived from synthesised face shapes.
//!
//! Rhubarb's shapes: A closed (P B M), B slightly open / clenched teeth, C open, D wide open,
//! E slightly rounded, F puckered, G F/V (upper teeth on the lower lip), H L (tongue up),
//! X rest. We see lips, not teeth or tongue, so the mapping reads three measures of the face,
//! each relative to the speaker's own range in the model: the inner opening, the mouth width and
//! the lower lip's visible thickness. See `docs/rhubarb-mapping.md`.

use crate::decoding::{FaceFrame, Source};
use crate::face::{FaceShape, FACE_FRAME_MS};
use crate::model::Model;
use serde::Serialize;

/// One of Rhubarb's mouth shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum RhubarbShape {
    /// Closed (P, B, M).
    A,
    /// Slightly open, teeth together.
    B,
    /// Open.
    C,
    /// Wide open.
    D,
    /// Slightly rounded.
    E,
    /// Puckered.
    F,
    /// F/V.
    G,
    /// L.
    H,
    /// Rest (silence).
    X,
}

impl RhubarbShape {
    /// The letter Rhubarb writes.
    pub fn letter(self) -> char {
        match self {
            RhubarbShape::A => 'A',
            RhubarbShape::B => 'B',
            RhubarbShape::C => 'C',
            RhubarbShape::D => 'D',
            RhubarbShape::E => 'E',
            RhubarbShape::F => 'F',
            RhubarbShape::G => 'G',
            RhubarbShape::H => 'H',
            RhubarbShape::X => 'X',
        }
    }
}

/// A cue: a shape held from `start` to `end` seconds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MouthCue {
    /// Start in seconds.
    pub start: f64,
    /// End in seconds.
    pub end: f64,
    /// Shape letter.
    pub value: String,
}

/// The speaker's ranges, measured over the model's shapes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeStats {
    /// Lip height at the 90th percentile (a well-open mouth).
    pub open_height: f32,
    /// Median mouth width.
    pub neutral_width: f32,
    /// Median lower-lip thickness (y57 - y66).
    pub lower_lip: f32,
    /// Lip height at or below which the mouth is closed.
    pub closed_height: f32,
}

fn lower_lip(s: &FaceShape) -> f32 {
    match (s.point(57), s.point(66)) {
        (Some(a), Some(b)) => a.1 - b.1,
        _ => 0.0,
    }
}

fn percentile(mut v: Vec<f32>, p: f32) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * p).round() as usize]
}

impl ShapeStats {
    /// Ranges of the states' and sequences' shapes of `model`.
    pub fn of_model(model: &Model) -> Self {
        let shapes: Vec<&FaceShape> = model
            .states
            .iter()
            .chain(model.sequences.iter().flatten())
            .collect();
        Self {
            open_height: percentile(shapes.iter().map(|s| s.lip_height()).collect(), 0.9).max(1e-3),
            neutral_width: percentile(shapes.iter().map(|s| s.lip_width()).collect(), 0.5)
                .max(1e-3),
            lower_lip: percentile(shapes.iter().map(|s| lower_lip(s)).collect(), 0.5),
            closed_height: model.layout.closed_lip_height,
        }
    }

    /// The Rhubarb shape of one face.
    pub fn classify(&self, shape: &FaceShape, source: Source) -> RhubarbShape {
        if source == Source::Silence {
            return RhubarbShape::X;
        }
        let h = shape.lip_height();
        let open = h / self.open_height;
        let width = shape.lip_width() / self.neutral_width;
        if h <= self.closed_height || open < 0.08 {
            RhubarbShape::A
        } else if open < 0.3 && lower_lip(shape) < 0.75 * self.lower_lip {
            RhubarbShape::G
        } else if width < 0.88 && open < 0.5 {
            RhubarbShape::F
        } else if width < 0.94 {
            RhubarbShape::E
        } else if open < 0.3 {
            RhubarbShape::B
        } else if open < 0.5 {
            RhubarbShape::H
        } else if open < 0.85 {
            RhubarbShape::C
        } else {
            RhubarbShape::D
        }
    }
}

/// Mouth cues of a track: runs of frames with the same shape merged into one cue.
pub fn mouth_cues(frames: &[FaceFrame], stats: &ShapeStats) -> Vec<MouthCue> {
    let frame_s = FACE_FRAME_MS as f64 / 1000.0;
    let mut cues: Vec<MouthCue> = Vec::new();
    for f in frames {
        let letter = stats.classify(&f.shape, f.source).letter().to_string();
        let start = f.index as f64 * frame_s;
        let end = start + frame_s;
        match cues.last_mut() {
            Some(c) if c.value == letter => c.end = end,
            _ => cues.push(MouthCue {
                start,
                end,
                value: letter,
            }),
        }
    }
    cues
}

/// Rhubarb's JSON format.
#[cfg(not(target_arch = "wasm32"))]
pub fn to_rhubarb_json(cues: &[MouthCue], sound_file: &str) -> String {
    let duration = cues.last().map_or(0.0, |c| c.end);
    let doc = serde_json::json!({
        "metadata": { "soundFile": sound_file, "duration": (duration * 100.0).round() / 100.0 },
        "mouthCues": cues.iter().map(|c| serde_json::json!({
            "start": (c.start * 100.0).round() / 100.0,
            "end": (c.end * 100.0).round() / 100.0,
            "value": c.value,
        })).collect::<Vec<_>>(),
    });
    serde_json::to_string_pretty(&doc).unwrap_or_default()
}

/// Rhubarb's TSV format: one `start<TAB>shape` line per cue, then the end time with `X`.
pub fn to_rhubarb_tsv(cues: &[MouthCue]) -> String {
    let mut out = String::new();
    for c in cues {
        out.push_str(&format!("{:.2}\t{}\n", c.start, c.value));
    }
    if let Some(last) = cues.last() {
        out.push_str(&format!("{:.2}\tX\n", last.end));
    }
    out
}
