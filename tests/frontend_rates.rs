//! Sample-rate independence: the same sound at 16, 22.05, 44.1 and 48 kHz gives the same
//! features within stated tolerances; 8 kHz gives narrowband features with comparable energy.
//!
//! Differences are measured on voiced frames against 44.1 kHz. "c" means the liftered cepstra
//! c1..c12 (their spread over speech is about 25 units per coefficient); "E" is log energy
//! in nepers (1 neper = 4.34 dB).
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/prerequisite.rs"]
mod prerequisite;

use std::path::{Path, PathBuf};
use std::process::Command;

use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::{analyse, Analysis, FrontEndConfig};

struct Stats {
    energy_max: f32,
    cepstra_max: f32,
    cepstra_p99: f32,
    cepstra_rms: f32,
    features_rms: f32,
}

/// Differences between two analyses of the same sound over frames voiced in `reference`.
fn compare(ours: &Analysis, reference: &Analysis) -> Stats {
    let n = ours.raw.len().min(reference.raw.len());
    let mut energy_max = 0.0f32;
    let mut cepstral = Vec::new();
    let mut feature_sq = 0.0f64;
    let mut feature_count = 0usize;
    for k in (0..n).filter(|&k| reference.voiced[k]) {
        energy_max = energy_max.max((ours.raw[k][0] - reference.raw[k][0]).abs());
        for d in 1..13 {
            cepstral.push((ours.raw[k][d] - reference.raw[k][d]).abs());
        }
        for d in 0..27 {
            let diff = f64::from(ours.features[k][d] - reference.features[k][d]);
            feature_sq += diff * diff;
            feature_count += 1;
        }
    }
    assert!(!cepstral.is_empty(), "no voiced frames to compare");
    let rms = (cepstral.iter().map(|&x| f64::from(x * x)).sum::<f64>() / cepstral.len() as f64)
        .sqrt() as f32;
    cepstral.sort_by(f32::total_cmp);
    Stats {
        energy_max,
        cepstra_max: cepstral[cepstral.len() - 1],
        cepstra_p99: cepstral[cepstral.len() * 99 / 100],
        cepstra_rms: rms,
        features_rms: (feature_sq / feature_count as f64).sqrt() as f32,
    }
}

fn report(label: &str, rate: u32, s: &Stats) {
    println!(
        "{label:>9} {rate:>6} Hz: E max {:.4} | c max {:.2} p99 {:.2} rms {:.3} | 27-D rms {:.3}",
        s.energy_max, s.cepstra_max, s.cepstra_p99, s.cepstra_rms, s.features_rms
    );
}

/// Tolerances: bounds about 1.4x the measured differences (also in docs/frontend.md).
struct Tolerance {
    energy_max: f32,
    cepstra_max: f32,
    cepstra_p99: f32,
    cepstra_rms: f32,
    features_rms: f32,
}

fn assert_within(rate: u32, s: &Stats, t: &Tolerance) {
    assert!(
        s.energy_max <= t.energy_max,
        "{rate} Hz: log energy differs by {}",
        s.energy_max
    );
    assert!(
        s.cepstra_max <= t.cepstra_max,
        "{rate} Hz: cepstra max diff {}",
        s.cepstra_max
    );
    assert!(
        s.cepstra_p99 <= t.cepstra_p99,
        "{rate} Hz: cepstra p99 diff {}",
        s.cepstra_p99
    );
    assert!(
        s.cepstra_rms <= t.cepstra_rms,
        "{rate} Hz: cepstra rms diff {}",
        s.cepstra_rms
    );
    assert!(
        s.features_rms <= t.features_rms,
        "{rate} Hz: 27-D rms diff {}",
        s.features_rms
    );
}

// Measured (synthetic, against 44.1 kHz): 22.05 kHz E 0.0017, c max 2.8 / p99 1.35 / rms 0.47,
// 27-D rms 0.27; 48 kHz E 0.0021, c 4.1 / 1.7 / 0.47, 27-D 0.34; 16 kHz E 0.0059,
// c 11.0 / 4.2 / 1.37, 27-D 0.87. At 16 kHz the top band reaches Nyquist, where the Hamming
// window's slowly decaying side lobes fold back; that is most of the larger difference.
const SYNTHETIC_WIDEBAND: Tolerance = Tolerance {
    energy_max: 0.005,
    cepstra_max: 6.0,
    cepstra_p99: 2.5,
    cepstra_rms: 0.7,
    features_rms: 0.5,
};

const SYNTHETIC_16K: Tolerance = Tolerance {
    energy_max: 0.01,
    cepstra_max: 15.0,
    cepstra_p99: 6.0,
    cepstra_rms: 2.0,
    features_rms: 1.3,
};

#[test]
fn synthetic_sound_gives_the_same_features_at_every_rate() {
    let cfg = FrontEndConfig::default();
    let at = |rate| analyse(&speech_like(rate, 4.0, 21), rate, &cfg).expect("analysis");
    let reference = at(44_100);
    let stats: Vec<_> = [
        (16_000, &SYNTHETIC_16K),
        (22_050, &SYNTHETIC_WIDEBAND),
        (48_000, &SYNTHETIC_WIDEBAND),
    ]
    .into_iter()
    .map(|(rate, tolerance)| (rate, tolerance, compare(&at(rate), &reference)))
    .collect();
    for (rate, _, s) in &stats {
        report("synthetic", *rate, s);
    }
    for (rate, tolerance, s) in &stats {
        assert_within(*rate, s, tolerance);
    }
}

#[test]
fn narrowband_8k_keeps_energy_and_silence_but_not_cepstra() {
    let cfg = FrontEndConfig::default();
    assert!(cfg.is_narrowband(8_000) && cfg.is_narrowband(11_025));
    assert!(!cfg.is_narrowband(16_000));
    assert_eq!(cfg.effective_mel_high_hz(8_000), 4_000.0);
    let wide = analyse(&speech_like(16_000, 4.0, 21), 16_000, &cfg).expect("analysis");
    let narrow = analyse(&speech_like(8_000, 4.0, 21), 8_000, &cfg).expect("analysis");
    assert_eq!(narrow.raw.len(), wide.raw.len(), "same timing");
    let s = compare(&narrow, &wide);
    report("8k vs 16k", 8_000, &s);
    let agree = narrow
        .voiced
        .iter()
        .zip(&wide.voiced)
        .filter(|(a, b)| a == b)
        .count();
    let agreement = agree as f32 / wide.voiced.len() as f32;
    let mut energy: Vec<f32> = (0..wide.raw.len())
        .filter(|&k| wide.voiced[k])
        .map(|k| (narrow.raw[k][0] - wide.raw[k][0]).abs())
        .collect();
    energy.sort_by(f32::total_cmp);
    let median = energy[energy.len() / 2];
    println!("8k vs 16k: voiced agreement {agreement:.3}, median |dE| {median:.3}");
    assert!(agreement >= 0.95, "voiced mask agreement {agreement}");
    assert!(median <= 0.1, "median energy difference {median}");
    // The cepstra describe 0-4 kHz instead of 0-8 kHz: they are a different feature space.
    assert!(
        s.cepstra_rms > 5.0,
        "narrowband cepstra unexpectedly close: {}",
        s.cepstra_rms
    );
}

fn read_float_wav(path: &Path) -> (Vec<f32>, u32) {
    let mut reader = hound::WavReader::open(path).expect("sox output opens");
    let rate = reader.spec().sample_rate;
    let samples = reader
        .samples::<f32>()
        .map(|s| s.expect("sox output decodes"))
        .collect();
    (samples, rate)
}

#[test]
fn espeak_speech_resampled_with_sox_gives_the_same_features() {
    if !prerequisite::require(
        "espeak_speech_resampled_with_sox_gives_the_same_features",
        &["espeak-ng", "sox"],
    ) {
        return;
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("frontend_rates");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let source = dir.join("speech.wav");
    let spoke = Command::new("espeak-ng")
        .args(["-v", "en", "-w"])
        .arg(&source)
        .arg("The quick brown fox jumps over the lazy dog. She sells sea shells by the sea shore.")
        .status()
        .expect("espeak-ng runs");
    assert!(spoke.success());
    let cfg = FrontEndConfig::default();
    let at = |rate: u32| {
        let out = dir.join(format!("speech_{rate}.wav"));
        let status = Command::new("sox")
            .arg(&source)
            .args(["-e", "floating-point", "-b", "32", "-r", &rate.to_string()])
            .arg(&out)
            .args(["rate", "-v", "-b", "99"])
            .status()
            .expect("sox runs");
        assert!(status.success());
        let (samples, got) = read_float_wav(&out);
        assert_eq!(got, rate);
        analyse(&samples, rate, &cfg).expect("analysis")
    };
    let reference = at(44_100);
    // espeak-ng speaks at 22.05 kHz; 16 kHz loses what lies near 8 kHz in sox's transition band.
    let stats: Vec<_> = [
        (16_000, &ESPEAK_16K_TOLERANCE),
        (22_050, &ESPEAK_TOLERANCE),
        (48_000, &ESPEAK_TOLERANCE),
    ]
    .into_iter()
    .map(|(rate, tolerance)| (rate, tolerance, compare(&at(rate), &reference)))
    .collect();
    for (rate, _, s) in &stats {
        report("espeak", *rate, s);
    }
    for (rate, tolerance, s) in &stats {
        assert_within(*rate, s, tolerance);
    }
}

// Measured (espeak-ng at 22.05 kHz, sox `rate -v -b 99`, against 44.1 kHz): 22.05 kHz E 0.0005,
// c max 3.0 / p99 1.3 / rms 0.31, 27-D rms 0.21; 48 kHz E 0.0014, c 4.2 / 1.4 / 0.33, 27-D 0.23;
// 16 kHz E 0.043, c 9.8 / 3.7 / 0.89, 27-D 0.62 (sox's anti-alias filter removes part of the top
// band, and fricative energy near 8 kHz).
const ESPEAK_TOLERANCE: Tolerance = Tolerance {
    energy_max: 0.005,
    cepstra_max: 6.0,
    cepstra_p99: 2.5,
    cepstra_rms: 0.6,
    features_rms: 0.4,
};

const ESPEAK_16K_TOLERANCE: Tolerance = Tolerance {
    energy_max: 0.06,
    cepstra_max: 14.0,
    cepstra_p99: 5.5,
    cepstra_rms: 1.3,
    features_rms: 0.9,
};
