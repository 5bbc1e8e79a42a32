//! The front end against librosa/scipy test vectors (tools/reference/make_frontend_reference.py)
//! computed in float64 with the same parameters from espeak-ng speech at 16 kHz.
#![cfg(not(target_arch = "wasm32"))]

use std::path::PathBuf;

use lipsync_hmm::features::{expand, raw_frames, FrontEndConfig};
use serde::Deserialize;

#[derive(Deserialize)]
struct Params {
    frame_ms: f32,
    mel_bands: usize,
    mel_low_hz: f32,
    mel_high_hz: f32,
    pre_emphasis: f32,
    lifter: f32,
    power_floor: f32,
    delta_window: usize,
}

#[derive(Deserialize)]
struct Reference {
    sample_rate: u32,
    params: Params,
    frames: usize,
    raw: Vec<[f32; 13]>,
    delta: Vec<[f32; 7]>,
    delta2: Vec<[f32; 7]>,
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/frontend")
        .join(name)
}

fn read_wav(path: &PathBuf) -> (Vec<f32>, u32) {
    let mut reader = hound::WavReader::open(path).expect("fixture WAV opens");
    let spec = reader.spec();
    assert_eq!((spec.channels, spec.bits_per_sample), (1, 16));
    let samples = reader
        .samples::<i16>()
        .map(|s| f32::from(s.expect("fixture WAV decodes")) / 32768.0)
        .collect();
    (samples, spec.sample_rate)
}

/// Largest |ours - reference| per column over the given frames.
fn max_diff<const N: usize>(
    ours: impl Iterator<Item = [f32; N]>,
    reference: &[[f32; N]],
) -> [f32; N] {
    let mut worst = [0.0f32; N];
    for (a, b) in ours.zip(reference) {
        for d in 0..N {
            worst[d] = worst[d].max((a[d] - b[d]).abs());
        }
    }
    worst
}

#[test]
fn matches_librosa_reference_at_16k() {
    let text = std::fs::read_to_string(fixture("reference_16k.json")).expect("fixture JSON");
    let reference: Reference = serde_json::from_str(&text).expect("fixture JSON parses");
    let (samples, rate) = read_wav(&fixture("reference_16k.wav"));
    assert_eq!(rate, reference.sample_rate);

    // librosa has no per-frame DC removal; everything else is the default front end.
    let cfg = FrontEndConfig {
        remove_dc: false,
        ..FrontEndConfig::default()
    };
    let p = &reference.params;
    assert_eq!(
        (
            p.frame_ms,
            p.mel_bands,
            p.mel_low_hz,
            p.mel_high_hz,
            p.pre_emphasis,
            p.lifter
        ),
        (
            cfg.frame_ms,
            cfg.mel_bands,
            cfg.mel_low_hz,
            cfg.mel_high_hz,
            cfg.pre_emphasis,
            cfg.lifter
        ),
        "the fixture was made with other parameters than FrontEndConfig::default()"
    );
    assert_eq!(
        (p.power_floor, p.delta_window),
        (cfg.power_floor, cfg.delta_window)
    );

    let raw = raw_frames(&samples, rate, &cfg).expect("features");
    assert_eq!(raw.len(), reference.frames);
    // Deltas do not depend on the means, so the un-normalised frames can be expanded.
    let features = expand(&raw, &cfg);

    let raw_diff = max_diff(raw.iter().copied(), &reference.raw);
    let pick = |f: &[f32; 27], offsets: [usize; 7]| offsets.map(|i| f[i]);
    let delta_diff = max_diff(
        features
            .iter()
            .map(|f| pick(f, [1, 15, 16, 17, 18, 19, 20])),
        &reference.delta,
    );
    let delta2_diff = max_diff(
        features
            .iter()
            .map(|f| pick(f, [2, 21, 22, 23, 24, 25, 26])),
        &reference.delta2,
    );
    let cepstral = raw_diff[1..].iter().copied().fold(0.0, f32::max);
    println!(
        "max |diff| log energy {:.2e}, c1..c12 {cepstral:.2e}",
        raw_diff[0]
    );
    println!("max |diff| deltas {delta_diff:?}");
    println!("max |diff| delta-deltas {delta2_diff:?}");

    // Measured: log energy 5e-6, cepstra 7.5e-5, deltas 1.7e-5, delta-deltas 2.3e-5 (f32 here
    // against float64 there, fixture rounded to 7 significant digits). Bounds: about 7x that.
    assert!(raw_diff[0] <= 5e-5, "log energy differs by {}", raw_diff[0]);
    assert!(cepstral <= 5e-4, "cepstra differ by up to {cepstral}");
    for d in delta_diff.iter().chain(&delta2_diff) {
        assert!(*d <= 2e-4, "deltas differ by {d}");
    }
}
