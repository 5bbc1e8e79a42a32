//! Avatar weights of the default model: silence is `sil` with the blend shapes at rest, the
//! model's most open faces are `jawOpen` and `aa`, every weight stays in range, the weights
//! follow a real synthesised track, the CLI writes them, and the native bits equal the fixture
//! the wasm test compares with. After retraining the default model, regenerate the fixture with
//! `LIPSYNC_BLESS=1 cargo test --test avatar_weights`.
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/avatar_case.rs"]
mod avatar_case;
#[path = "common/blessed_fixture.rs"]
mod blessed_fixture;

use lipsync_hmm::audio::decode::decode_file;
use lipsync_hmm::decoding::{synthesize, DecodeSettings, Source};
use lipsync_hmm::face::avatar::{AvatarWeights, BLENDSHAPES, VISEMES, VRM_EXPRESSIONS};
use lipsync_hmm::model::{from_bytes, Model};
use lipsync_hmm::output::avatar_rig;
use lipsync_hmm::smoothing::SmoothingSettings;
use std::path::Path;
use std::process::Command;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/avatar/default_model_weights.bin"
);
const SPEECH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/frontend/reference_16k.wav"
);
const MODEL_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.lsm");

fn model() -> Model {
    from_bytes(avatar_case::MODEL).expect("default model parses")
}

fn get(names: &[&str], values: &[f32], name: &str) -> f32 {
    values[names.iter().position(|n| *n == name).expect("known name")]
}

fn check_ranges(w: &AvatarWeights) {
    for v in w.to_flat() {
        assert!((0.0..=1.0).contains(&v), "weight {v} out of 0..1");
    }
    let visemes: f32 = w.visemes.iter().sum();
    assert!((visemes - 1.0).abs() < 1e-5, "visemes sum to {visemes}");
    let vrm: f32 = w.vrm.iter().sum();
    assert!(vrm <= 1.0 + 1e-5, "VRM sums to {vrm}");
}

#[test]
fn silence_is_sil_with_every_blend_shape_at_rest() {
    let model = model();
    let w = avatar_rig(&model).weights(&model.silence_shape);
    assert!(get(&VISEMES, &w.visemes, "sil") > 0.99, "{:?}", w.visemes);
    for (name, v) in BLENDSHAPES.iter().zip(w.blendshapes) {
        assert!(v < 0.05, "{name} = {v} at rest");
    }
    assert!(w.vrm.iter().all(|&v| v < 0.05), "{:?}", w.vrm);
}

#[test]
fn the_models_most_open_faces_are_jaw_open_and_aa() {
    let model = model();
    let rig = avatar_rig(&model);
    let mut states = model.states.clone();
    states.sort_by(|a, b| b.lip_height().total_cmp(&a.lip_height()));
    let open: Vec<AvatarWeights> = states[..4].iter().map(|s| rig.weights(s)).collect();
    let top = |names: &[&str], values: &[f32]| {
        let best = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        names[values
            .iter()
            .position(|&v| v == best)
            .expect("a largest weight")]
        .to_string()
    };
    for w in &open {
        let bs = |name| get(&BLENDSHAPES, &w.blendshapes, name);
        let vis = |name| get(&VISEMES, &w.visemes, name);
        assert!(bs("jawOpen") > 0.7, "{:?}", w.blendshapes);
        assert!(bs("mouthClose") < 0.3);
        assert!(vis("sil") < 0.05);
        // Wide open: aa, or E when the mouth is also spread, leads (the rig blends the
        // neighbouring prototypes, so a mouth a little less open shares its weight with kk).
        assert!(
            ["aa", "E"].contains(&top(&VISEMES, &w.visemes).as_str()),
            "{:?}",
            w.visemes
        );
        assert!(vis("aa") + vis("E") > 0.5, "{:?}", w.visemes);
        assert!(
            ["aa", "ee"].contains(&top(&VRM_EXPRESSIONS, &w.vrm).as_str()),
            "{:?}",
            w.vrm
        );
    }
    // The one of them least spread or rounded is aa.
    let shape_change = |w: &AvatarWeights| w.blendshapes[2] + w.blendshapes[3] + w.blendshapes[4];
    let plain = open
        .iter()
        .min_by(|a, b| shape_change(a).total_cmp(&shape_change(b)))
        .expect("four states");
    assert_eq!(top(&VISEMES, &plain.visemes), "aa", "{:?}", plain.visemes);
    assert_eq!(top(&VRM_EXPRESSIONS, &plain.vrm), "aa", "{:?}", plain.vrm);
}

#[test]
fn every_model_shape_has_weights_in_range() {
    let model = model();
    let rig = avatar_rig(&model);
    for s in avatar_case::shapes() {
        check_ranges(&rig.weights(&s));
    }
}

fn correlation(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len() as f32;
    let (ma, mb) = (a.iter().sum::<f32>() / n, b.iter().sum::<f32>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

#[test]
fn weights_follow_a_synthesised_speech_track() {
    let model = model();
    let rig = avatar_rig(&model);
    let audio = decode_file(Path::new(SPEECH)).expect("speech fixture");
    let track = synthesize(
        &model,
        &audio.samples,
        audio.sample_rate,
        &DecodeSettings::recommended(),
        &SmoothingSettings::default(),
    )
    .expect("synthesis");
    let weights: Vec<AvatarWeights> = track
        .frames
        .iter()
        .map(|f| rig.face_weights(&f.shape, f.source == Source::Silence))
        .collect();
    weights.iter().for_each(check_ranges);
    for (f, w) in track.frames.iter().zip(&weights) {
        if f.source == Source::Silence {
            assert_eq!(w.visemes[0], 1.0, "a silent face is sil");
            assert_eq!(w.vrm, [0.0; 5]);
        }
    }
    let voiced: Vec<usize> = (0..track.frames.len())
        .filter(|&i| track.frames[i].source != Source::Silence)
        .collect();
    assert!(voiced.len() > 20, "{} voiced faces", voiced.len());
    // The lip opening the 2D face shows, and the avatar's lip gap (jawOpen - mouthClose).
    let opening: Vec<f32> = voiced
        .iter()
        .map(|&i| track.frames[i].shape.lip_height())
        .collect();
    let gap: Vec<f32> = voiced
        .iter()
        .map(|&i| weights[i].blendshapes[0] - weights[i].blendshapes[1])
        .collect();
    let r = correlation(&opening, &gap);
    println!(
        "lip gap vs opening over {} voiced faces: r = {r:.3}",
        voiced.len()
    );
    assert!(r > 0.9, "lip gap follows the opening: r = {r}");
    let speaking = voiced
        .iter()
        .filter(|&&i| weights[i].visemes[0] < 0.5)
        .count();
    assert!(
        speaking * 2 > voiced.len(),
        "{speaking} of {} voiced faces are mostly sil",
        voiced.len()
    );
}

#[test]
fn native_weights_equal_the_fixture_bit_for_bit() {
    blessed_fixture::assert_equals_blessed_fixture(
        FIXTURE,
        &avatar_case::avatar_values(),
        "avatar weights",
    );
}

fn synth(format: &str, out: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_lipsync"))
        .args([
            "synth", SPEECH, "--model", MODEL_PATH, "--format", format, "--out",
        ])
        .arg(out)
        .output()
        .expect("run lipsync");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
}

#[test]
fn the_cli_writes_each_kind_as_json_or_csv_by_extension() {
    let dir = std::env::temp_dir().join(format!("lipsync-avatar-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for (format, names) in [
        ("visemes", &VISEMES[..]),
        ("blendshapes", &BLENDSHAPES[..]),
        ("vrm", &VRM_EXPRESSIONS[..]),
    ] {
        let csv_path = dir.join(format!("{format}.csv"));
        synth(format, &csv_path);
        let csv = std::fs::read_to_string(&csv_path).expect("csv written");
        let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
        assert_eq!(header[..2], ["frame", "time_s"]);
        assert_eq!(&header[2..], names);
        let rows = csv.lines().count() - 1;
        assert!(rows > 60, "{rows} rows");

        let json_path = dir.join(format!("{format}.json"));
        synth(format, &json_path);
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json_path).expect("json written"))
                .expect("valid JSON");
        assert_eq!(doc["kind"], format);
        assert_eq!(doc["frames"].as_array().expect("frames").len(), rows);
        for name in names {
            let v = doc["frames"][0]["weights"][name]
                .as_f64()
                .expect("named weight");
            assert!((0.0..=1.0).contains(&v));
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
