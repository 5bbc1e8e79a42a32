//! Offline analysis: the parts of `Analysis` agree with each other, mean scopes, edge cases.
#![cfg(not(target_arch = "wasm32"))]

use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::{
    analyse, FeatureError, FrontEndConfig, MeanScope, FEATURE_DIMS, GROUP_DIMS, GROUP_OFFSETS,
};

fn mean_of(frames: impl Iterator<Item = f32>) -> f32 {
    let (sum, n) = frames.fold((0.0f64, 0usize), |(s, n), x| (s + f64::from(x), n + 1));
    (sum / n as f64) as f32
}

#[test]
fn analysis_parts_are_consistent() {
    let rate = 22_050;
    let samples = speech_like(rate, 3.0, 31);
    let a = analyse(&samples, rate, &FrontEndConfig::default()).expect("analysis");
    assert_eq!(a.raw.len(), 300);
    assert_eq!(a.features.len(), 300);
    for k in 0..a.raw.len() {
        assert_eq!(a.voiced[k], a.raw[k][0] >= a.threshold);
        // Statics are the raw frame minus the means, in group order.
        assert_eq!(a.features[k][0], a.raw[k][0] - a.means[0]);
        for c in 1..=12 {
            assert_eq!(a.features[k][2 + c], a.raw[k][c] - a.means[c]);
        }
    }
    // Voiced-frame means: the voiced frames' normalised statics average to zero.
    for d in 0..13 {
        let avg = mean_of((0..300).filter(|&k| a.voiced[k]).map(|k| a.raw[k][d]));
        assert!((avg - a.means[d]).abs() < 1e-4, "dimension {d}");
    }
    assert_eq!(GROUP_OFFSETS[4] + GROUP_DIMS[4], FEATURE_DIMS);
}

#[test]
fn all_frames_scope_averages_everything() {
    let rate = 16_000;
    let samples = speech_like(rate, 3.0, 32);
    let cfg = FrontEndConfig {
        mean_scope: MeanScope::AllFrames,
        ..FrontEndConfig::default()
    };
    let all = analyse(&samples, rate, &cfg).expect("analysis");
    let voiced = analyse(&samples, rate, &FrontEndConfig::default()).expect("analysis");
    let energy_all = mean_of(all.raw.iter().map(|f| f[0]));
    assert!((all.means[0] - energy_all).abs() < 1e-4);
    // Pauses pull the all-frames energy mean far below the voiced one.
    assert!(voiced.means[0] - all.means[0] > 1.0);
    assert_eq!(all.threshold, voiced.threshold);
}

#[test]
fn empty_and_tiny_inputs() {
    let cfg = FrontEndConfig::default();
    let empty = analyse(&[], 16_000, &cfg).expect("empty input is fine");
    assert!(empty.raw.is_empty() && empty.features.is_empty() && empty.voiced.is_empty());
    assert!(empty.threshold.is_finite());
    // One sample: frame 0 is centred at 5 ms, outside the input.
    assert!(analyse(&[0.1], 16_000, &cfg)
        .expect("analysis")
        .raw
        .is_empty());
    let short = analyse(&[0.1; 81], 16_000, &cfg).expect("analysis");
    assert_eq!(short.features.len(), 1);
    assert!(short.features[0].iter().all(|x| x.is_finite()));
}

#[test]
fn errors_say_what_and_where() {
    let cfg = FrontEndConfig::default();
    let mut samples = vec![0.0f32; 1000];
    samples[417] = f32::INFINITY;
    let err = analyse(&samples, 16_000, &cfg).err();
    assert_eq!(
        err,
        Some(FeatureError::NonFiniteSample {
            index: 417,
            value: f32::INFINITY
        })
    );
    let message = err.map(|e| e.to_string()).unwrap_or_default();
    assert!(message.contains("sample 417"), "{message}");
    let err = analyse(&samples[..10], 7_000, &cfg).err();
    assert_eq!(
        err,
        Some(FeatureError::UnsupportedSampleRate { rate: 7_000 })
    );
    let bad = FrontEndConfig {
        mel_low_hz: 5_000.0,
        ..FrontEndConfig::default()
    };
    let message = analyse(&[0.0; 100], 8_000, &bad)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(message.contains("mel_low_hz"), "{message}");
}

#[test]
fn config_round_trips_through_serde() {
    let cfg = FrontEndConfig {
        causal_deltas: true,
        mean_scope: MeanScope::AllFrames,
        ..FrontEndConfig::default()
    };
    let json = serde_json::to_string(&cfg).expect("serialise");
    let back: FrontEndConfig = serde_json::from_str(&json).expect("deserialise");
    assert_eq!(back, cfg);
}
