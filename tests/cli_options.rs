//! Options the command line would otherwise ignore or misread are refused with a message and
//! exit code 2 (as clap's own usage errors), and the combinations that make sense still run.
//! `docs/robustness.md` lists each case.
#![cfg(not(target_arch = "wasm32"))]

mod robustness_support;

use std::path::{Path, PathBuf};
use std::time::Duration;

use lipsync_hmm::features::synthetic::speech_like;
use robustness_support::*;

const DEADLINE: Duration = Duration::from_secs(60);

/// A model and a 2 s speech WAV in a temporary directory.
struct Inputs {
    dir: TempDir,
}

impl Inputs {
    fn new(tag: &str) -> Self {
        let dir = TempDir::new(tag);
        std::fs::write(dir.join("model.lsm"), tiny_model_bytes()).expect("write model");
        let samples = speech_like(16_000, 2.0, 7);
        std::fs::write(dir.join("speech.wav"), wav_i16(&samples, 16_000, 1)).expect("write wav");
        Inputs { dir }
    }

    fn path(&self, name: &str) -> String {
        self.dir.join(name).to_str().expect("utf-8 path").to_owned()
    }

    fn synth(&self, extra: &[&str]) -> CliRun {
        let (input, model, out) = (
            self.path("speech.wav"),
            self.path("model.lsm"),
            self.path("out.csv"),
        );
        let mut args = vec!["synth", &input, "--model", &model, "--out", &out];
        args.extend_from_slice(extra);
        lipsync(&args, DEADLINE)
    }
}

/// Exit code 2, every `needle` in the message, and no output written.
fn assert_refused(run: &CliRun, needles: &[&str]) {
    assert_eq!(run.code, Some(2), "exit code; stderr: {}", run.stderr);
    for needle in needles {
        assert!(
            run.stderr.contains(needle),
            "'{needle}' missing from: {}",
            run.stderr
        );
    }
}

#[test]
fn real_time_options_without_realtime_are_refused() {
    let inputs = Inputs::new("cli-rt-only");
    for extra in [
        &["--calibrate", "3"][..],
        &["--hangover", "4"],
        &["--low-latency"],
    ] {
        let run = inputs.synth(extra);
        assert_refused(&run, &[extra[0], "--realtime"]);
        assert!(
            !inputs.dir.join("out.csv").exists(),
            "{extra:?} wrote output"
        );
    }
    let run = inputs.synth(&[
        "--realtime",
        "--calibrate",
        "1",
        "--hangover",
        "4",
        "--low-latency",
    ]);
    assert!(run.ok, "{}", run.stderr);
    assert!(run.stdout.contains("wrote 50 frames"), "{}", run.stdout);
}

#[test]
fn offline_options_with_realtime_are_refused() {
    let inputs = Inputs::new("cli-offline-only");
    for extra in [&["--search", "paper"][..], &["--bridge", "4"]] {
        let mut args = vec!["--realtime"];
        args.extend_from_slice(extra);
        let run = inputs.synth(&args);
        assert_refused(&run, &[extra[0], "cannot be used with", "--realtime"]);
    }
    let run = inputs.synth(&["--search", "paper", "--bridge", "4"]);
    assert!(run.ok, "{}", run.stderr);
    assert!(run.stdout.contains("wrote 50 frames"), "{}", run.stdout);
}

#[test]
fn negative_or_nan_soft_temperatures_are_refused() {
    let inputs = Inputs::new("cli-soft");
    let run = inputs.synth(&["--soft=-0.5"]);
    assert_refused(&run, &["--soft", "-0.5 is negative"]);
    for nan in ["NaN", "inf"] {
        let run = inputs.synth(&["--soft", nan]);
        assert_refused(&run, &["--soft", "is not a finite number"]);
    }
    let run = inputs.synth(&["--calibrate", "0", "--realtime"]);
    assert_refused(&run, &["--calibrate", "0 s is outside 0.1..=600 seconds"]);
    let run = inputs.synth(&["--vtln", "0.1"]);
    assert_refused(&run, &["--vtln", "`warp` is 0.1, must lie in 0.5..=2"]);
    let run = inputs.synth(&["--vtln", "likely"]);
    assert_refused(&run, &["--vtln", "none of off, likelihood, distortion"]);
    for good in ["off", "likelihood", "distortion", "1.1"] {
        let run = inputs.synth(&["--vtln", good]);
        assert!(run.ok, "--vtln {good}: {}", run.stderr);
    }
    assert!(inputs.synth(&["--soft", "0"]).ok);
}

#[test]
fn voiced_min_outside_one_to_four_is_refused() {
    let inputs = Inputs::new("cli-voiced-min");
    for bad in ["0", "5"] {
        let run = inputs.synth(&["--voiced-min", bad]);
        assert_refused(&run, &["--voiced-min", "is outside 1..=4"]);
    }
    let corpus = TempDir::new("cli-voiced-min-corpus");
    let out = inputs.path("never.lsm");
    let run = lipsync(
        &[
            "train",
            "--corpus",
            corpus.path().to_str().expect("utf-8"),
            "--out",
            &out,
            "--voiced-min",
            "9",
        ],
        DEADLINE,
    );
    assert_refused(&run, &["--voiced-min", "9 is outside 1..=4"]);
    let run = inputs.synth(&["--voiced-min", "4"]);
    assert!(run.ok, "{}", run.stderr);
}

/// A corpus of three clips (two train, one test) and the small model.
fn eval_corpus(tag: &str) -> (TempDir, PathBuf) {
    let dir = TempDir::new(tag);
    write_corpus(dir.path(), 3);
    let model = dir.join("model.lsm");
    std::fs::write(&model, tiny_model_bytes()).expect("write model");
    (dir, model)
}

fn eval(corpus: &Path, model: &Path, extra: &[&str]) -> CliRun {
    let mut args = vec![
        "eval",
        "--corpus",
        corpus.to_str().expect("utf-8"),
        "--model",
        model.to_str().expect("utf-8"),
        "--no-baselines",
    ];
    args.extend_from_slice(extra);
    lipsync(&args, DEADLINE)
}

#[test]
fn unparsable_eval_smoothing_values_are_refused_by_name() {
    let (corpus, model) = eval_corpus("cli-eval-smoothing");
    let run = eval(corpus.path(), &model, &["--smoothing", "0.5,0.5,x,0.35"]);
    assert_refused(
        &run,
        &[
            "--smoothing",
            "state_sequence (value 3): 'x' is not a number",
        ],
    );
    let run = eval(corpus.path(), &model, &["--smoothing", "0.5,0.5,0.5"]);
    assert_refused(
        &run,
        &["--smoothing", "3 comma-separated values given, 4 needed"],
    );
    let run = eval(corpus.path(), &model, &["--smoothing", "0.5,-1,0.5,0.35"]);
    assert_refused(&run, &["state_state (value 2): -1 is negative"]);
    for (flag, value, needle) in [
        ("--soft", "nan", "is not a finite number"),
        ("--voiced-min", "0", "is outside 1..=4"),
        ("--threshold-offset", "inf", "is not a finite number"),
        ("--conditions", "bogus", "condition 'bogus'"),
        ("--conditions-out", "table.json", "--conditions"),
        ("--condition-seed", "3", "--conditions"),
        ("--vtln", "fast", "none of off, likelihood, distortion"),
        ("--vtln", "3", "`warp` is 3, must lie in 0.5..=2"),
        ("--vtln-prior", "nan", "is not a finite number"),
    ] {
        let run = eval(corpus.path(), &model, &[flag, value]);
        assert_refused(&run, &[flag, needle]);
    }
    let run = eval(corpus.path(), &model, &["--smoothing", "0.5,0.5,0.5,0.35"]);
    assert!(run.ok, "{}", run.stderr);
    assert!(run.stdout.contains("1 test clips"), "{}", run.stdout);
}

#[test]
fn eval_errors_name_the_clip_or_the_file() {
    let (corpus, model) = eval_corpus("cli-eval-names");
    // The test clip recorded at a rate the front end refuses.
    let samples = speech_like(7_999, 4.0, 102);
    std::fs::write(corpus.join("clip02.wav"), wav_i16(&samples, 7_999, 1)).expect("write wav");
    let run = eval(corpus.path(), &model, &[]);
    assert_eq!(run.code, Some(1), "{}", run.stderr);
    assert!(
        run.stderr
            .contains("clip clip02: unsupported sample rate 7999 Hz"),
        "{}",
        run.stderr
    );
    let missing = corpus.join("missing.lsm");
    let run = eval(corpus.path(), &missing, &[]);
    assert_eq!(run.code, Some(1), "{}", run.stderr);
    assert!(
        run.stderr.contains(missing.to_str().expect("utf-8")),
        "{}",
        run.stderr
    );
}

/// `lipsync train` on the corpus in `dir` with `json` as its settings file; returns the run,
/// the settings path and the model path.
fn train_in(dir: &TempDir, json: &str, extra: &[&str]) -> (CliRun, PathBuf, PathBuf) {
    let settings = dir.join("settings.json");
    std::fs::write(&settings, json).expect("write settings");
    let out = dir.join("model.lsm");
    let (corpus, out_arg, settings_arg) = (
        dir.path().to_str().expect("utf-8"),
        out.to_str().expect("utf-8"),
        settings.to_str().expect("utf-8"),
    );
    let mut args = vec![
        "train",
        "--corpus",
        corpus,
        "--out",
        out_arg,
        "--settings",
        settings_arg,
    ];
    args.extend_from_slice(extra);
    (lipsync(&args, DEADLINE), settings, out)
}

fn train_with_settings(tag: &str, json: &str) -> (CliRun, PathBuf) {
    let dir = TempDir::new(tag);
    let (run, settings, out) = train_in(&dir, json, &[]);
    assert!(!out.exists(), "a model was written");
    (run, settings)
}

#[test]
fn unknown_keys_in_train_settings_are_refused() {
    let (run, settings) =
        train_with_settings("cli-settings-top", r#"{"face_states": 4, "sequencs": 6}"#);
    assert_refused(
        &run,
        &[
            settings.to_str().expect("utf-8"),
            "unknown field `sequencs`",
        ],
    );
    let (run, _) = train_with_settings("cli-settings-nested", r#"{"frontend": {"mel_band": 20}}"#);
    assert_refused(&run, &["unknown field `mel_band`"]);
    let (run, _) = train_with_settings(
        "cli-settings-refine",
        r#"{"refine": {"lambda": 1.0, "componets": 4}}"#,
    );
    assert_refused(&run, &["unknown field `componets`"]);
    let (run, _) = train_with_settings(
        "cli-settings-augment",
        r#"{"augment": {"copies": 1, "pich": {"probability": 0.5, "range": [-100, 100]}}}"#,
    );
    assert_refused(&run, &["unknown field `pich`"]);
}

#[test]
fn fit_on_originals_needs_augmentation_and_known_parts() {
    let dir = TempDir::new("cli-fit-on-originals");
    let (run, _, out) = train_in(&dir, "{}", &["--fit-on-originals", "live"]);
    assert_refused(&run, &["--fit-on-originals", "--augment"]);
    let (bad, _, _) = train_in(
        &dir,
        "{}",
        &["--augment", "noise", "--fit-on-originals", "live,refiner"],
    );
    assert_refused(&bad, &["unknown model part 'refiner'", "codebooks"]);
    assert!(!out.exists(), "a model was written");
}

#[test]
fn known_train_settings_keys_still_train() {
    let dir = TempDir::new("cli-settings-ok");
    write_corpus(dir.path(), 6);
    let json = serde_json::json!({
        "codebook_sizes": [8, 8, 8, 8, 8],
        "vq_max_samples": 4000,
        "kmeans_iterations": 8,
        "face_states": 4,
        "sequences": 6,
        "cluster_windows": 400,
        "min_windows": 3,
        "max_windows": 30,
        "hmm": {"max_iterations": 5}
    });
    let (run, _, out) = train_in(&dir, &json.to_string(), &["--no-refine"]);
    assert!(run.ok, "{}", run.stderr);
    assert!(out.exists());
}
