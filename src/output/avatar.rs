//! Avatar tracks: the visemes, ARKit blend shapes or VRM expressions of every face of a track
//! (see `crate::face::avatar`), as CSV or JSON.

use crate::decoding::{FaceFrame, Source};
use crate::face::avatar::{AvatarRig, AvatarWeights, BLENDSHAPES, VISEMES, VRM_EXPRESSIONS};
use crate::face::FACE_FPS;
use crate::model::Model;
use std::fmt::Write as _;

/// Which avatar convention a track is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AvatarKind {
    /// The 15 Oculus/Meta visemes.
    Visemes,
    /// The ARKit blend shapes of a mouth and jaw.
    Blendshapes,
    /// The five VRM 1.0 mouth expressions.
    Vrm,
}

impl AvatarKind {
    /// The weight names, in column order.
    pub fn names(self) -> &'static [&'static str] {
        match self {
            AvatarKind::Visemes => &VISEMES,
            AvatarKind::Blendshapes => &BLENDSHAPES,
            AvatarKind::Vrm => &VRM_EXPRESSIONS,
        }
    }

    /// The name used in files and on the command line.
    pub fn label(self) -> &'static str {
        match self {
            AvatarKind::Visemes => "visemes",
            AvatarKind::Blendshapes => "blendshapes",
            AvatarKind::Vrm => "vrm",
        }
    }

    fn pick(self, w: &AvatarWeights) -> &[f32] {
        match self {
            AvatarKind::Visemes => &w.visemes,
            AvatarKind::Blendshapes => &w.blendshapes,
            AvatarKind::Vrm => &w.vrm,
        }
    }
}

/// The avatar rig of a model: its silence shape is the neutral face, its states and sequence
/// frames give the ranges.
pub fn avatar_rig(model: &Model) -> AvatarRig {
    AvatarRig::new(
        &model.silence_shape,
        model.states.iter().chain(model.sequences.iter().flatten()),
    )
}

fn time_s(f: &FaceFrame) -> f64 {
    f.index as f64 / FACE_FPS as f64
}

/// CSV: `frame,time_s` then one column per weight name, 4 decimals.
pub fn to_avatar_csv(frames: &[FaceFrame], rig: &AvatarRig, kind: AvatarKind) -> String {
    let mut out = String::from("frame,time_s");
    for name in kind.names() {
        let _ = write!(out, ",{name}");
    }
    out.push('\n');
    for f in frames {
        let _ = write!(out, "{},{:.3}", f.index, time_s(f));
        for v in kind.pick(&rig.face_weights(&f.shape, f.source == Source::Silence)) {
            let _ = write!(out, ",{v:.4}");
        }
        out.push('\n');
    }
    out
}

/// JSON: `{ "fps": 25, "kind": "visemes", "names": [...], "frames": [{ "frame", "time_s",
/// "weights": { name: value, ... } }] }`, values rounded to 4 decimals; `names` lists the
/// weights in column order (the objects' keys are sorted).
#[cfg(not(target_arch = "wasm32"))]
pub fn to_avatar_json(frames: &[FaceFrame], rig: &AvatarRig, kind: AvatarKind) -> String {
    use serde_json::{json, Map, Value};
    let round = |v: f32| (f64::from(v) * 1e4).round() / 1e4;
    let rows: Vec<Value> = frames
        .iter()
        .map(|f| {
            let weights = rig.face_weights(&f.shape, f.source == Source::Silence);
            let mut named = Map::new();
            for (name, v) in kind.names().iter().zip(kind.pick(&weights)) {
                named.insert((*name).to_string(), json!(round(*v)));
            }
            json!({ "frame": f.index, "time_s": time_s(f), "weights": named })
        })
        .collect();
    let doc = json!({
        "fps": FACE_FPS,
        "kind": kind.label(),
        "names": kind.names(),
        "frames": rows,
    });
    serde_json::to_string(&doc).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::FaceShape;

    fn frames() -> (AvatarRig, Vec<FaceFrame>) {
        let mut neutral = FaceShape::default();
        // A mouth 0.5 wide; the lower lip (57, 66) below the upper (50-52, 62).
        for (id, x, y) in [(48u8, -0.25f32, 0.0f32), (54, 0.25, 0.0), (57, 0.0, 0.1)] {
            let slot = crate::face::slot_of(id).expect("animated point");
            neutral.xy[2 * slot] = x;
            neutral.xy[2 * slot + 1] = y;
        }
        let mut open = neutral;
        for id in [57u8, 66, 8] {
            let slot = crate::face::slot_of(id).expect("animated point");
            open.xy[2 * slot + 1] += 0.3;
        }
        let rig = AvatarRig::new(&neutral, &[neutral, open, open]);
        let frame = |index, shape| FaceFrame {
            index,
            shape,
            source: Source::State { state: 0 },
            log_prob: 0.0,
        };
        (rig, vec![frame(0, neutral), frame(1, open)])
    }

    #[test]
    fn csv_has_a_column_per_name_and_a_row_per_frame() {
        let (rig, frames) = frames();
        let csv = to_avatar_csv(&frames, &rig, AvatarKind::Vrm);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "frame,time_s,aa,ih,ou,ee,oh");
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[1], "0,0.000,0.0000,0.0000,0.0000,0.0000,0.0000");
        assert!(lines[2].starts_with("1,0.040,"));
        let aa: f32 = lines[2]
            .split(',')
            .nth(2)
            .expect("the test's input is valid")
            .parse()
            .expect("the test's input is valid");
        assert!(aa > 0.8, "{csv}");
    }

    #[cfg(not(target_arch = "wasm32"))]
    #[test]
    fn json_names_every_weight_in_order() {
        let (rig, frames) = frames();
        let text = to_avatar_json(&frames, &rig, AvatarKind::Visemes);
        let doc: serde_json::Value =
            serde_json::from_str(&text).expect("the test's input is valid");
        assert_eq!(doc["kind"], "visemes");
        assert_eq!(
            doc["names"]
                .as_array()
                .expect("the test's input is valid")
                .len(),
            15
        );
        assert_eq!(doc["frames"][0]["weights"]["sil"], 1.0);
        assert_eq!(doc["frames"][1]["time_s"], 0.04);
        assert!(
            doc["frames"][1]["weights"]["aa"]
                .as_f64()
                .expect("the test's input is valid")
                > 0.8
        );
    }
}
