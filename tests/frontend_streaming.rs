//! Streaming front end: equals batch for any block sizes, calibration and adaptive modes, with
//! and without variance normalisation, robustness against bad samples.
#![cfg(not(target_arch = "wasm32"))]

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::{
    analyse, compute_means, compute_spread, expand, normalise, raw_frames, scales_for,
    silence_threshold, subtract, Analysis, FrontEndConfig, Normalisation, StreamFrame,
    StreamPriors, StreamingFrontEnd,
};
use proptest::prelude::*;

const SECONDS: f32 = 1.6;
// 44 056 Hz (some video soundtracks) has 25 distinct frame-centre phases: more than the
// analyser caches, so it also covers windows computed on the fly.
const RATES: [u32; 7] = [8_000, 11_025, 16_000, 22_050, 44_056, 44_100, 48_000];

fn config(causal: bool) -> FrontEndConfig {
    FrontEndConfig {
        causal_deltas: causal,
        ..FrontEndConfig::default()
    }
}

/// A test signal and its batch analysis.
type Case = (Vec<f32>, Analysis);

/// Signal and batch analysis per (rate, causal), computed once.
fn batch(rate: u32, causal: bool) -> Case {
    static CACHE: OnceLock<Mutex<HashMap<(u32, bool), Case>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = cache.lock().unwrap_or_else(|e| e.into_inner());
    map.entry((rate, causal))
        .or_insert_with(|| {
            let samples = speech_like(rate, SECONDS, 7);
            let analysis = analyse(&samples, rate, &config(causal)).expect("batch analysis");
            (samples, analysis)
        })
        .clone()
}

fn stream(
    front: &mut StreamingFrontEnd,
    samples: &[f32],
    blocks: &[usize],
    finish: bool,
) -> Vec<StreamFrame> {
    let mut out = Vec::new();
    let mut sink = |f: &StreamFrame| out.push(*f);
    let mut pos = 0;
    let mut i = 0;
    while pos < samples.len() {
        let len = blocks[i % blocks.len()].min(samples.len() - pos);
        front.push(&samples[pos..pos + len], &mut sink);
        pos += len;
        i += 1;
    }
    if finish {
        front.finish(&mut sink);
    }
    out
}

fn assert_equals_batch(frames: &[StreamFrame], analysis: &Analysis) {
    assert_eq!(frames.len(), analysis.features.len(), "frame count");
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.index, k as u64);
        assert_eq!(f.features, analysis.features[k], "features of frame {k}");
        assert_eq!(f.voiced, analysis.voiced[k], "voiced flag of frame {k}");
        assert_eq!(f.log_energy, analysis.raw[k][0]);
        assert!(!f.calibrating);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn streaming_equals_batch_for_any_block_sizes(
        rate_index in 0..RATES.len(),
        causal in any::<bool>(),
        blocks in prop::collection::vec(1usize..=4096, 1..16),
    ) {
        let rate = RATES[rate_index];
        let (samples, analysis) = batch(rate, causal);
        let norm = Normalisation::fixed_from(&analysis);
        let mut front = StreamingFrontEnd::new(rate, &config(causal), norm).expect("front end");
        let frames = stream(&mut front, &samples, &blocks, true);
        assert_equals_batch(&frames, &analysis);
    }
}

#[test]
fn worklet_quanta_and_single_samples_equal_batch() {
    for &rate in &[22_050, 48_000] {
        let (samples, analysis) = batch(rate, false);
        let norm = Normalisation::fixed_from(&analysis);
        let mut front = StreamingFrontEnd::new(rate, &config(false), norm).expect("front end");
        for blocks in [[128usize].as_slice(), &[1], &[4096]] {
            let frames = stream(&mut front, &samples, blocks, true);
            assert_equals_batch(&frames, &analysis);
        }
    }
}

#[test]
fn frames_arrive_with_the_stated_lookahead() {
    let rate = 16_000;
    let (samples, _) = batch(rate, false);
    for causal in [false, true] {
        let norm = Normalisation::Fixed {
            means: [0.0; 13],
            threshold: 0.0,
            scales: [1.0; 13],
        };
        let mut front = StreamingFrontEnd::new(rate, &config(causal), norm).expect("front end");
        let lookahead = front.lookahead_frames() as u64;
        assert_eq!(lookahead, if causal { 0 } else { 2 });
        let expected_latency = if causal { 7.5 } else { 27.5 };
        assert_eq!(front.latency_ms(), expected_latency);
        // Push 1 s: frame k's window ends at (10k + 17.5) ms, so frames up to 98 are complete,
        // and the last one emitted is 98 minus the lookahead.
        let frames = stream(&mut front, &samples[..16_000], &[128], false);
        assert_eq!(frames.last().map(|f| f.index), Some(98 - lookahead));
    }
}

#[test]
fn calibration_uses_the_first_seconds_exactly_like_batch() {
    let rate = 22_050;
    let cfg = config(false);
    let samples = speech_like(rate, 4.0, 11);
    let seconds = 2.0;
    let calibration_frames = 200;

    let mut front = StreamingFrontEnd::new(rate, &cfg, Normalisation::Calibrate { seconds })
        .expect("front end");
    assert_eq!(front.calibration_progress(), 0.0);
    let mut frames = Vec::new();
    let mut progress = Vec::new();
    for block in samples.chunks(128) {
        front.push(block, &mut |f: &StreamFrame| frames.push(*f));
        progress.push(front.calibration_progress());
    }
    assert!(
        progress.windows(2).all(|p| p[0] <= p[1]),
        "progress is monotone"
    );
    assert_eq!(front.calibration_progress(), 1.0);

    let raw = raw_frames(&samples, rate, &cfg).expect("batch");
    let (threshold, means, _) = batch_calibration(&raw[..calibration_frames], &cfg);
    assert_eq!(front.threshold(), threshold);
    assert_eq!(front.means(), means);

    let normalised: Vec<_> = raw.iter().map(|f| subtract(f, &means)).collect();
    let expected = expand(&normalised, &cfg);
    for f in &frames {
        let k = f.index as usize;
        assert_eq!(f.calibrating, k < calibration_frames, "frame {k}");
        if k >= calibration_frames {
            assert_eq!(f.features, expected[k], "frame {k} after calibration");
            assert_eq!(f.voiced, raw[k][0] >= threshold);
        }
    }
}

#[test]
fn adaptive_mode_follows_a_change_of_level() {
    let rate = 16_000;
    let cfg = config(false);
    // 8 s of speech, then the same speech 12 dB louder (a gain change at the microphone).
    let quiet = speech_like(rate, 8.0, 3);
    let loud: Vec<f32> = quiet.iter().map(|x| x * 4.0).collect();
    let input: Vec<f32> = quiet.iter().chain(&loud).copied().collect();

    let norm = Normalisation::Adaptive {
        time_constant_s: 2.0,
    };
    let mut front = StreamingFrontEnd::new(rate, &cfg, norm).expect("front end");
    let mut frames = Vec::new();
    for block in input.chunks(128) {
        front.push(block, &mut |f: &StreamFrame| frames.push(*f));
    }

    let batch = analyse(&quiet, rate, &cfg).expect("batch");
    let mean_voiced_energy = |from: usize, to: usize| {
        let voiced: Vec<f32> = frames[from..to]
            .iter()
            .filter(|f| f.voiced)
            .map(|f| f.features[0])
            .collect();
        voiced.iter().sum::<f32>() / voiced.len().max(1) as f32
    };
    // Warmed up on the quiet part: voiced mask agrees with the batch analysis of it, and the
    // normalised energy of voiced frames is near zero, as in batch.
    let agree = (400..800)
        .filter(|&k| frames[k].voiced == batch.voiced[k])
        .count();
    assert!(agree >= 380, "voiced mask agrees on {agree} of 400 frames");
    let settled_quiet = mean_voiced_energy(400, 800);
    // Six time constants after the step the running means have caught up with +12 dB
    // (ln 16 = 2.77 in log-energy units).
    let settled_loud = mean_voiced_energy(1200, 1590);
    assert!(
        settled_quiet.abs() < 0.5,
        "quiet part: mean E {settled_quiet}"
    );
    assert!(settled_loud.abs() < 0.5, "loud part: mean E {settled_loud}");
    let threshold_quiet = batch.threshold;
    let rise = front.threshold() - threshold_quiet;
    println!("adaptive: mean voiced E {settled_quiet:.3} before, {settled_loud:.3} after the step; threshold rose {rise:.3} (ln 16 = 2.773)");
    assert!((rise - 16f32.ln()).abs() < 0.5, "threshold rose by {rise}");
    assert!(frames
        .iter()
        .all(|f| f.features.iter().all(|x| x.is_finite())));
    // The adaptive mode has no warm-up: nothing is provisional, nothing muted.
    assert!(frames.iter().all(|f| !f.calibrating && !f.muted));
    assert_eq!(front.calibration_progress(), 1.0);
}

#[test]
fn non_finite_samples_are_zeroed_and_counted() {
    let rate = 16_000;
    let cfg = config(false);
    let mut samples = speech_like(rate, 1.0, 5);
    for i in [100, 2_000, 2_001, 9_999] {
        samples[i] = f32::NAN;
    }
    samples[5_000] = f32::INFINITY;
    samples[5_001] = f32::NEG_INFINITY;
    let norm = Normalisation::Calibrate { seconds: 0.5 };
    let mut front = StreamingFrontEnd::new(rate, &cfg, norm).expect("front end");
    let frames = stream(&mut front, &samples, &[128], true);
    assert_eq!(front.non_finite_samples(), 6);
    assert_eq!(frames.len(), 100);
    assert!(frames
        .iter()
        .all(|f| f.features.iter().all(|x| x.is_finite())));

    // Batch refuses the same input and says where.
    match analyse(&samples, rate, &cfg) {
        Err(lipsync_hmm::features::FeatureError::NonFiniteSample { index, .. }) => {
            assert_eq!(index, 100)
        }
        other => panic!("expected NonFiniteSample, got {other:?}"),
    }
    front.reset();
    assert_eq!(front.non_finite_samples(), 0);
    assert_eq!(front.calibration_progress(), 0.0);
}

#[test]
fn extreme_and_degenerate_input_never_breaks_streaming() {
    let cfg = config(false);
    let norm = Normalisation::Adaptive {
        time_constant_s: 1.0,
    };
    let mut front = StreamingFrontEnd::new(48_000, &cfg, norm).expect("front end");
    let mut count = 0;
    let mut finite = true;
    let mut sink = |f: &StreamFrame| {
        count += 1;
        finite &= f.features.iter().all(|x| x.is_finite());
    };
    front.push(&[], &mut sink);
    front.push(&vec![0.0; 48_000], &mut sink);
    front.push(&vec![f32::MAX; 4_800], &mut sink);
    front.push(&vec![-1e30; 4_800], &mut sink);
    front.finish(&mut sink);
    assert_eq!(count, 120);
    assert!(finite);
}

#[test]
fn finish_keeps_what_was_learnt_and_reset_forgets_it() {
    let rate = 16_000;
    let cfg = config(false);
    let samples = speech_like(rate, 2.0, 9);
    let norm = Normalisation::Calibrate { seconds: 1.0 };
    let mut front = StreamingFrontEnd::new(rate, &cfg, norm).expect("front end");
    let first = stream(&mut front, &samples, &[512], true);
    let means = front.means();
    // A second stream starts at frame 0 and uses the calibration of the first.
    let second = stream(&mut front, &samples, &[512], true);
    assert_eq!(second.len(), first.len());
    assert_eq!(second[0].index, 0);
    assert!(first[..100].iter().all(|f| f.calibrating));
    assert!(second.iter().all(|f| !f.calibrating));
    assert_eq!(front.means(), means);
    assert_eq!(second[150].features, first[150].features);
    front.reset();
    assert_eq!(front.calibration_progress(), 0.0);
}

#[test]
fn rejects_bad_rates_and_configs() {
    let cfg = FrontEndConfig::default();
    let norm = || Normalisation::Adaptive {
        time_constant_s: 3.0,
    };
    assert!(StreamingFrontEnd::new(7_999, &cfg, norm()).is_err());
    assert!(StreamingFrontEnd::new(192_001, &cfg, norm()).is_err());
    assert!(StreamingFrontEnd::new(8_000, &cfg, norm()).is_ok());
    assert!(StreamingFrontEnd::new(192_000, &cfg, norm()).is_ok());
    let bad = Normalisation::Calibrate { seconds: 0.0 };
    assert!(StreamingFrontEnd::new(16_000, &cfg, bad).is_err());
    let bad_cfg = FrontEndConfig {
        mel_bands: 5,
        ..FrontEndConfig::default()
    };
    let err = StreamingFrontEnd::new(16_000, &bad_cfg, norm()).err();
    assert!(err.is_some_and(|e| e.to_string().contains("mel_bands")));
}

#[test]
fn grouped_emission_skips_the_lookahead_and_keeps_the_first_frames_exact() {
    let rate = 48_000;
    let (samples, analysis) = batch(rate, false);
    let norm = Normalisation::fixed_from(&analysis);
    let mut front = StreamingFrontEnd::new(rate, &config(false), norm).expect("front end");
    front.set_emit_groups(4);
    // 1 s: frames up to 98 have complete windows; groups end at frames 3, 7, ..., 95, so 96
    // frames are out, where waiting for the lookahead gives 97 (0..=96).
    let frames = stream(&mut front, &samples[..48_000], &[128], false);
    assert_eq!(frames.len(), 96);
    let statics = |f: &[f32; 27]| {
        let mut s = vec![f[0]];
        s.extend_from_slice(&f[3..15]);
        s
    };
    let mut differ = 0;
    for f in &frames {
        let k = f.index as usize;
        let expected = &analysis.features[k];
        assert_eq!(f.voiced, analysis.voiced[k], "voiced flag of frame {k}");
        assert_eq!(
            statics(&f.features),
            statics(expected),
            "statics of frame {k}"
        );
        if k % 4 < 2 {
            assert_eq!(
                &f.features, expected,
                "frame {k}: its delta window is complete"
            );
        } else {
            differ += usize::from(&f.features != expected);
            // The deltas see the group's last frame repeated, exactly as batch analysis of the
            // input up to the end of the group would.
            let end = k - k % 4 + 3;
            let normalised: Vec<_> = analysis.raw[..=end]
                .iter()
                .map(|r| subtract(r, &analysis.means))
                .collect();
            let truncated = expand(&normalised, &config(false));
            assert_eq!(
                f.features, truncated[k],
                "frame {k} against batch up to {end}"
            );
        }
    }
    assert!(
        differ > 40,
        "only {differ} of the last two frames per group differ"
    );
    // Back to per-frame emission: equal to batch again.
    front.reset();
    front.set_emit_groups(1);
    let frames = stream(&mut front, &samples, &[128], true);
    assert_equals_batch(&frames, &analysis);
}

/// Threshold, means and spread of the batch computation on `calibration`.
fn batch_calibration(
    calibration: &[[f32; 13]],
    cfg: &FrontEndConfig,
) -> (f32, [f32; 13], [f32; 13]) {
    let energies: Vec<f32> = calibration.iter().map(|f| f[0]).collect();
    let threshold = silence_threshold(&energies, cfg);
    let voiced: Vec<bool> = energies.iter().map(|&e| e >= threshold).collect();
    let means = compute_means(calibration, &voiced, cfg.mean_scope);
    let spread = compute_spread(calibration, &voiced, cfg.mean_scope, &means);
    (threshold, means, spread)
}

fn variance_config() -> FrontEndConfig {
    FrontEndConfig {
        normalise_variance: true,
        ..FrontEndConfig::default()
    }
}

#[test]
fn variance_normalised_streaming_equals_batch_with_the_batch_normalisation() {
    for &rate in &[16_000, 44_100] {
        let samples = speech_like(rate, SECONDS, 7);
        let analysis = analyse(&samples, rate, &variance_config()).expect("analysis");
        assert!(
            analysis.scales.iter().all(|&s| s != 1.0),
            "variance normalisation scales every dimension"
        );
        let plain = analyse(&samples, rate, &FrontEndConfig::default()).expect("analysis");
        assert_eq!(plain.scales, [1.0; 13]);
        assert_eq!(plain.spread, analysis.spread);
        // Voiced frames come out with unit variance in every static dimension.
        let voiced: Vec<_> = (0..analysis.features.len())
            .filter(|&k| analysis.voiced[k])
            .collect();
        for (d, at) in [(0usize, 0usize), (1, 3), (12, 14)] {
            let var = voiced
                .iter()
                .map(|&k| analysis.features[k][at].powi(2))
                .sum::<f32>()
                / voiced.len() as f32;
            assert!((var - 1.0).abs() < 1e-3, "dimension {d}: variance {var}");
        }
        let norm = Normalisation::fixed_from(&analysis);
        let mut front = StreamingFrontEnd::new(rate, &variance_config(), norm).expect("front end");
        for blocks in [[128usize].as_slice(), &[1], &[4096, 7, 333]] {
            let frames = stream(&mut front, &samples, blocks, true);
            assert_equals_batch(&frames, &analysis);
        }
    }
}

#[test]
fn variance_calibration_uses_the_first_seconds_exactly_like_batch() {
    let rate = 22_050;
    let cfg = variance_config();
    let samples = speech_like(rate, 4.0, 11);
    let calibration_frames = 200;
    let mut front = StreamingFrontEnd::new(rate, &cfg, Normalisation::Calibrate { seconds: 2.0 })
        .expect("front end");
    let frames = stream(&mut front, &samples, &[128], false);
    // Batch analysis of the calibration's 2 s gives the same numbers.
    let raw = raw_frames(&samples, rate, &cfg).expect("batch");
    let (_, means, spread) = batch_calibration(&raw[..calibration_frames], &cfg);
    assert_eq!(front.means(), means);
    assert_eq!(front.scales(), scales_for(&spread, true));
    let normalised: Vec<_> = raw
        .iter()
        .map(|f| normalise(f, &means, &front.scales()))
        .collect();
    let expected = expand(&normalised, &cfg);
    for f in frames
        .iter()
        .filter(|f| f.index as usize >= calibration_frames)
    {
        assert_eq!(f.features, expected[f.index as usize], "frame {}", f.index);
    }
}

#[test]
fn adaptive_variance_normalisation_converges_to_the_batch_one() {
    // A stream with priors (those of another signal), 20 s: once the stream's own frames
    // outweigh the priors its scales are the batch analysis's within the tolerance an
    // exponential average with a 3 s time constant allows on speech.
    let rate = 16_000;
    let cfg = variance_config();
    let samples = speech_like(rate, 20.0, 5);
    let other = analyse(&speech_like(rate, 4.0, 99), rate, &cfg).expect("analysis");
    let priors = StreamPriors::from_clips([(other.means, other.threshold, other.spread)]);
    let batch = analyse(&samples, rate, &cfg).expect("analysis");
    let norm = Normalisation::Adaptive {
        time_constant_s: 3.0,
    };
    let mut front = StreamingFrontEnd::with_priors(rate, &cfg, norm, priors).expect("front end");
    let mut frames = Vec::new();
    let mut worst_scale = 0.0f32;
    for (i, block) in samples.chunks(128).enumerate() {
        front.push(block, &mut |f: &StreamFrame| frames.push(*f));
        // From 10 s on, every 0.5 s.
        if i * 128 >= 10 * rate as usize && i % 62 == 0 {
            for (s, b) in front.scales().iter().zip(&batch.scales) {
                worst_scale = worst_scale.max((s / b - 1.0).abs());
            }
        }
    }
    let voiced: Vec<_> = frames
        .iter()
        .filter(|f| f.index >= 1000 && batch.voiced[f.index as usize])
        .collect();
    // Static features of voiced frames, in batch standard-deviation units.
    let statics = [0usize, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14];
    let mean_gap = voiced
        .iter()
        .map(|f| {
            statics
                .iter()
                .map(|&d| (f.features[d] - batch.features[f.index as usize][d]).abs())
                .sum::<f32>()
                / statics.len() as f32
        })
        .sum::<f32>()
        / voiced.len() as f32;
    println!("adaptive variance normalisation after 10 s: scales within {worst_scale:.3} of batch, statics {mean_gap:.3} sd apart on average");
    assert!(
        worst_scale < 0.25,
        "scales {worst_scale} off the batch ones"
    );
    assert!(mean_gap < 0.15, "statics {mean_gap} sd off the batch ones");
}
