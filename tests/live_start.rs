//! The live path from a cold start, as a user gets it: the microphone starts and the person
//! speaks at once. The default model on real speech (the committed front-end reference, "Shall
//! we see the sea? Yes, please.", 16 kHz), the worklet's options.
#![cfg(not(target_arch = "wasm32"))]

use lipsync_hmm::decoding::{realtime, FaceKind, LiveFace, RealtimeOptions, RealtimeSynth};
use lipsync_hmm::features::{analyse, Normalisation};
use lipsync_hmm::model::{from_bytes, Model};

const SPEECH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/frontend/reference_16k.wav"
);

fn model() -> Model {
    from_bytes(include_bytes!("../models/default.lsm")).expect("default model")
}

fn speech() -> (Vec<f32>, u32) {
    let mut reader = hound::WavReader::open(SPEECH).expect("speech fixture");
    let rate = reader.spec().sample_rate;
    let samples = reader
        .samples::<i16>()
        .map(|s| f32::from(s.expect("16-bit sample")) / 32768.0)
        .collect();
    (samples, rate)
}

/// A stream with the worklet's options.
fn live_synth(model: &Model, rate: u32, norm: Normalisation) -> RealtimeSynth {
    RealtimeSynth::new(model.clone(), rate, norm, RealtimeOptions::live()).expect("synth")
}

fn live(model: &Model, samples: &[f32], rate: u32, norm: Normalisation) -> Vec<LiveFace> {
    let mut synth = live_synth(model, rate, norm);
    let mut faces = Vec::new();
    for block in samples.chunks(128) {
        synth.push_live(block, &mut |f: &LiveFace| faces.push(*f));
    }
    faces
}

fn voiced(f: &LiveFace) -> bool {
    f.face.source.kind() != "silence"
}

/// End (ms) of the step of the first frame the offline analysis of the clip calls voiced.
fn first_voiced_frame_end_ms(model: &Model, samples: &[f32], rate: u32) -> f64 {
    let a = analyse(samples, rate, &model.frontend).expect("analysis");
    let k = a
        .voiced
        .iter()
        .position(|&v| v)
        .expect("the clip has voice");
    (k + 1) as f64 * f64::from(model.frontend.frame_ms)
}

#[test]
fn a_cold_stream_is_voiced_on_its_first_syllable() {
    let model = model();
    assert!(
        model.priors.is_some(),
        "the default model has stream priors"
    );
    let (samples, rate) = speech();
    let voice_at = first_voiced_frame_end_ms(&model, &samples, rate);
    for (name, norm) in [
        ("adaptive", realtime::adaptive()),
        ("calibrating 3 s", Normalisation::Calibrate { seconds: 3.0 }),
    ] {
        let faces = live(&model, &samples, rate, norm);
        let first = faces
            .iter()
            .find(|f| f.kind == FaceKind::Decision && voiced(f))
            .unwrap_or_else(|| panic!("{name}: no voiced face"));
        let lag = first.audio_end_ms - voice_at;
        println!("{name}: first voiced face {lag:.1} ms after the first voiced frame");
        assert!(lag <= 60.0, "{name}: first voiced face {lag:.1} ms late");
        // The mouth opens during the first syllable ("Shall", about 250 ms).
        let opening = faces
            .iter()
            .filter(|f| f.audio_end_ms <= voice_at + 250.0)
            .map(|f| f.face.shape.lip_height())
            .fold(f32::MIN, f32::max);
        let peak = faces
            .iter()
            .map(|f| f.face.shape.lip_height())
            .fold(f32::MIN, f32::max);
        assert!(
            opening > model.layout.closed_lip_height && opening >= 0.4 * peak,
            "{name}: lip height {opening} in the first syllable (peak {peak})"
        );
    }
    // The paper's calibration waits: nothing before it is over.
    let faces = live(
        &model,
        &samples,
        rate,
        Normalisation::WaitingCalibration { seconds: 1.5 },
    );
    assert!(faces
        .iter()
        .filter(|f| f.audio_end_ms < 1500.0)
        .all(|f| !voiced(f)));
    assert!(faces.iter().any(voiced), "voice after the calibration");
}

#[test]
fn the_fine_stream_keeps_the_decisions_and_fills_the_10_ms_grid() {
    let model = model();
    let (samples, rate) = speech();
    let faces = live(&model, &samples, rate, realtime::adaptive());
    let decisions: Vec<_> = faces
        .iter()
        .filter(|f| f.kind == FaceKind::Decision)
        .map(|f| f.face)
        .collect();
    // The decisions are the 25 fps track of the decisions-only stream, bit for bit.
    let mut synth = live_synth(&model, rate, realtime::adaptive());
    let mut track = Vec::new();
    for block in samples.chunks(128) {
        synth.push(block, &mut |f| track.push(*f));
    }
    assert_eq!(decisions, track);
    // Between two decisions, three provisional faces 10 ms apart, for the face being built.
    let mut moved = 0;
    for w in faces.windows(2) {
        let step = w[1].audio_end_ms - w[0].audio_end_ms;
        assert!((step - 10.0).abs() < 1e-9, "faces {step} ms apart");
        if w[1].kind == FaceKind::Provisional {
            let index = match w[0].kind {
                FaceKind::Decision => w[0].face.index + 1,
                FaceKind::Provisional => w[0].face.index,
            };
            assert_eq!(w[1].face.index, index);
            moved += usize::from(w[1].face.shape != w[0].face.shape);
        }
    }
    let provisional = faces.len() - decisions.len();
    assert!(
        provisional + 3 >= 3 * decisions.len(),
        "{provisional} provisional faces"
    );
    assert!(
        moved * 2 > provisional,
        "provisional faces move the mouth: {moved} of {provisional}"
    );
    // Block sizes do not matter, and the same input gives the same stream.
    let mut synth = live_synth(&model, rate, realtime::adaptive());
    let mut odd = Vec::new();
    for block in samples.chunks(37) {
        synth.push_live(block, &mut |f: &LiveFace| odd.push(*f));
    }
    let n = odd.len().min(faces.len());
    assert!(n + 4 >= faces.len());
    assert_eq!(odd[..n], faces[..n]);
    synth.reset();
    let mut again = Vec::new();
    for block in samples.chunks(128) {
        synth.push_live(block, &mut |f: &LiveFace| again.push(*f));
    }
    assert_eq!(again, faces, "reset starts a cold stream again");
}

#[test]
fn digital_silence_keeps_the_mouth_closed() {
    let model = model();
    let rate = 48_000;
    let faces = live(
        &model,
        &vec![0.0; 5 * rate as usize],
        rate,
        realtime::adaptive(),
    );
    assert!(faces.len() >= 4 * 124);
    assert!(faces.iter().all(|f| !voiced(f)));
    let first = faces[0].face.shape;
    assert!(
        faces.iter().all(|f| f.face.shape == first),
        "the mouth does not move in silence"
    );
    assert!(first.lip_height() <= model.silence_shape.lip_height() + 0.03);
    // And speech after the silence opens it.
    let (speech, speech_rate) = speech();
    let mut input = vec![0.0; 2 * speech_rate as usize];
    input.extend_from_slice(&speech);
    let faces = live(&model, &input, speech_rate, realtime::adaptive());
    assert!(faces
        .iter()
        .filter(|f| f.audio_end_ms < 2000.0)
        .all(|f| !voiced(f)));
    assert!(faces.iter().any(voiced));
}

#[test]
fn a_sudden_40_db_level_jump_still_moves_the_mouth() {
    let model = model();
    let (speech, rate) = speech();
    let quiet: Vec<f32> = speech.iter().map(|x| x * 0.01).collect();
    let seconds = speech.len() as f64 / f64::from(rate) * 1000.0;
    let (reference, _) = lip_range(&live(&model, &speech, rate, realtime::adaptive()), 0.0);
    // Quiet speech, then the same speech 40 dB louder. (The drop: the test below.)
    {
        let name = "up";
        let input: Vec<f32> = quiet.iter().chain(speech.iter()).copied().collect();
        let faces = live(&model, &input, rate, realtime::adaptive());
        assert!(faces
            .iter()
            .all(|f| f.face.shape.xy.iter().all(|v| v.is_finite())));
        let (range, voiced_faces) = lip_range(&faces, seconds);
        println!("40 dB {name}: lip-height range {range:.3} after the jump (alone {reference:.3}), {voiced_faces} voiced faces");
        assert!(
            voiced_faces >= 20,
            "{name}: {voiced_faces} voiced faces after the jump"
        );
        assert!(
            range >= 0.5 * reference,
            "{name}: lip-height range {range} after the jump"
        );
    }
}

/// `lipsync synth SPEECH --model default --out OUT.csv ARGS...`: (success, stdout + stderr).
fn synth_cli(args: &[&str]) -> (bool, String) {
    let out = std::env::temp_dir().join(format!("live_start_{}.csv", std::process::id()));
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.lsm");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_lipsync"))
        .args(["synth", SPEECH, "--model", model, "--out"])
        .arg(&out)
        .args(args)
        .output()
        .expect("run lipsync");
    let _ = std::fs::remove_file(&out);
    let text =
        String::from_utf8_lossy(&run.stdout).into_owned() + &String::from_utf8_lossy(&run.stderr);
    assert!(!text.contains("panicked"), "{args:?}: {text}");
    (run.status.success(), text)
}

/// The voiced count of `wrote N frames (M voiced) to ...`.
fn voiced_frames(text: &str) -> usize {
    let at = text.find(" voiced)").expect("summary line");
    let open = text[..at].rfind('(').expect("summary line");
    text[open + 1..at].parse().expect("voiced count")
}

#[test]
fn the_command_line_starts_warm_and_keeps_the_waiting_calibration_as_an_option() {
    let (ok, adaptive) = synth_cli(&["--realtime"]);
    assert!(ok, "{adaptive}");
    let (ok, calibrated) = synth_cli(&["--realtime", "--calibrate", "3"]);
    assert!(ok, "{calibrated}");
    let (ok, waiting) = synth_cli(&["--realtime", "--calibrate-wait", "2"]);
    assert!(ok, "{waiting}");
    // The clip is 2.9 s: a calibration that waits 2 s leaves the first sentence closed.
    let (a, c, w) = (
        voiced_frames(&adaptive),
        voiced_frames(&calibrated),
        voiced_frames(&waiting),
    );
    assert!(
        a >= 30 && c >= 30,
        "adaptive {a}, calibrating {c} voiced faces"
    );
    assert!(
        w < c / 2,
        "waiting calibration {w} voiced faces against {c}"
    );
    // Refused combinations say which option is wrong.
    let (ok, text) = synth_cli(&["--calibrate-wait", "2"]);
    assert!(!ok && text.contains("--realtime"), "{text}");
    let (ok, text) = synth_cli(&["--realtime", "--calibrate", "1", "--calibrate-wait", "2"]);
    assert!(!ok && text.contains("--calibrate"), "{text}");
    let (ok, text) = synth_cli(&["--realtime", "--calibrate-wait", "0"]);
    assert!(!ok && text.contains("0.1..=600"), "{text}");
}

#[test]
fn a_sudden_40_db_level_drop_moves_the_mouth_within_a_second() {
    let model = model();
    let (speech, rate) = speech();
    let clip_ms = speech.len() as f64 / f64::from(rate) * 1000.0;
    let voice_at = first_voiced_frame_end_ms(&model, &speech, rate);
    let (reference, _) = lip_range(&live(&model, &speech, rate, realtime::adaptive()), 0.0);
    // The speech, then the same speech 40 dB quieter, twice (the microphone's gain turned
    // down, or the speaker stepping back), over a converter's noise floor (white, -90 dB), in
    // the adaptive mode and after the page's 3 s calibration on the loud speech.
    let mut input: Vec<f32> = speech
        .iter()
        .copied()
        .chain(speech.iter().map(|x| x * 0.01))
        .chain(speech.iter().map(|x| x * 0.01))
        .collect();
    let mut seed = 0x2545_f491u32;
    for x in &mut input {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        // Uniform in [-1, 1) has mean square 1/3: scaled to -90 dB.
        *x += (seed as f32 / 2_147_483_648.0 - 1.0) * 3f32.sqrt() * 10f32.powf(-4.5);
    }
    // The clip ends in 360 ms of silence: those faces must stay closed (after the hangover).
    let pause_ms = 250.0;
    let modes = [
        ("adaptive", realtime::adaptive()),
        ("calibrated 3 s", Normalisation::Calibrate { seconds: 3.0 }),
    ];
    for (name, norm) in modes {
        let faces = live(&model, &input, rate, norm);
        let quiet_voice_at = clip_ms + voice_at;
        let lag = faces
            .iter()
            .find(|f| f.audio_end_ms > quiet_voice_at && voiced(f))
            .map(|f| f.audio_end_ms - quiet_voice_at)
            .unwrap_or_else(|| panic!("{name}: no voiced face after the drop"));
        let (range, voiced_faces) = lip_range(&faces, 2.0 * clip_ms);
        let opened_in_pauses = faces
            .iter()
            .filter(|f| {
                [2.0, 3.0].iter().any(|&k| {
                    f.audio_end_ms > k * clip_ms - pause_ms && f.audio_end_ms <= k * clip_ms
                })
            })
            .filter(|f| voiced(f))
            .count();
        println!("40 dB drop, {name}: first voiced face {lag:.0} ms after the quiet speech starts; second quiet copy: lip-height range {range:.3} (alone {reference:.3}), {voiced_faces} voiced faces; {opened_in_pauses} voiced faces in the quiet pauses");
        assert!(lag <= 1000.0, "{name}: the mouth waits {lag:.0} ms");
        assert!(
            voiced_faces >= 20 && range >= 0.5 * reference,
            "{name}: {voiced_faces} voiced faces, lip-height range {range} in the quiet speech"
        );
        assert_eq!(
            opened_in_pauses, 0,
            "{name}: the quiet pauses open the mouth"
        );
    }
}

/// Lip-height range and number of voiced faces from `from_ms` on.
fn lip_range(faces: &[LiveFace], from_ms: f64) -> (f32, usize) {
    let h: Vec<f32> = faces
        .iter()
        .filter(|f| f.audio_end_ms >= from_ms)
        .map(|f| f.face.shape.lip_height())
        .collect();
    let max = h.iter().copied().fold(f32::MIN, f32::max);
    let min = h.iter().copied().fold(f32::MAX, f32::min);
    let voiced_faces = faces
        .iter()
        .filter(|f| f.audio_end_ms >= from_ms && voiced(f))
        .count();
    (max - min, voiced_faces)
}
