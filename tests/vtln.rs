//! Vocal-tract-length normalisation at decode time (`features::vtln`, `decoding::warp_search`):
//! no warp is exactly the front end without VTLN, a voice with warped formants makes the search
//! choose the inverse warp, and the streaming front end under a warp equals batch.
#![cfg(not(target_arch = "wasm32"))]

use lipsync_hmm::audio::decode::decode_file;
use lipsync_hmm::audio::transform::warp_formants;
use lipsync_hmm::decoding::realtime::warp_reference;
use lipsync_hmm::decoding::{search_warp, DecodeSettings, WarpCriterion, WarpSearch};
use lipsync_hmm::features::{
    analyse, analyse_warped, raw_frames, raw_frames_warped, warp_grid, LiveWarpSettings,
    Normalisation, StreamFrame, StreamingFrontEnd,
};
use lipsync_hmm::model::{from_bytes, Model};

const SPEECH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/frontend/reference_16k.wav"
);

fn speech() -> (Vec<f32>, u32) {
    let audio = decode_file(std::path::Path::new(SPEECH)).expect("the speech fixture decodes");
    (audio.samples, audio.sample_rate)
}

fn default_model() -> Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.lsm");
    from_bytes(&std::fs::read(path).expect("read the default model")).expect("parse it")
}

#[test]
fn no_warp_gives_exactly_the_features_without_vtln() {
    let (samples, rate) = speech();
    let cfg = default_model().frontend;
    let plain = analyse(&samples, rate, &cfg).expect("analysis");
    assert_eq!(
        analyse_warped(&samples, rate, &cfg, 1.0).expect("warped"),
        plain
    );
    let raw = raw_frames(&samples, rate, &cfg).expect("raw");
    let several = raw_frames_warped(&samples, rate, &cfg, &[0.9, 1.0, 1.1]).expect("warps");
    assert_eq!(several[1], raw);
    // The other warps change the cepstra but never the energy.
    for warped in [&several[0], &several[2]] {
        assert!(warped.iter().zip(&raw).all(|(a, b)| a[0] == b[0]));
        let moved = warped
            .iter()
            .zip(&raw)
            .map(|(a, b)| (a[1] - b[1]).abs())
            .fold(0.0f32, f32::max);
        assert!(moved > 1.0, "c1 moved by at most {moved}");
    }
}

/// The warp chosen for the fixture speech with its formants moved by `formants`, on a grid
/// wide enough (0.625..1.6) that the fixture's synthetic voice is not at its edge.
fn chosen(model: &Model, formants: f64, criterion: WarpCriterion) -> f32 {
    let (samples, rate) = speech();
    let warped = warp_formants(&samples, rate, formants);
    let search = WarpSearch {
        criterion,
        warps: warp_grid(1.6, 21),
        prior: 0.0,
    };
    let decode = DecodeSettings::recommended();
    search_warp(model, &warped, rate, &search, &decode)
        .expect("search")
        .0
        .warp
}

#[test]
fn formants_moved_down_or_up_choose_the_inverse_warp() {
    let model = default_model();
    // One step of the grid is a factor of 1.6^(1/10) = 1.048.
    let step = 1.6f64.ln() / 10.0;
    for criterion in [WarpCriterion::Likelihood, WarpCriterion::Distortion] {
        let plain = chosen(&model, 1.0, criterion);
        for formants in [0.8, 1.25] {
            let got = chosen(&model, formants, criterion);
            // The fixture's own choice moved by the inverse of the formant factor, within two
            // grid steps (10 %) for the default criterion. The likelihood is flatter on the
            // default model, whose training copies had their vocal tracts perturbed (0.85-1.18):
            // three steps (2.7 for formants 1.25 on the model of 18 Dec 2026).
            let tolerance = match criterion {
                WarpCriterion::Distortion => 2.0,
                WarpCriterion::Likelihood => 3.0,
            };
            let expected = f64::from(plain) / formants;
            let off = (f64::from(got) / expected).ln().abs() / step;
            eprintln!("{criterion:?}: clean {plain}, formants {formants}: {got} (expected {expected:.3}, {off:.1} steps off)");
            assert!(
                (f64::from(got) - f64::from(plain)) * (1.0 - formants) > 0.0 && off <= tolerance,
                "{criterion:?}: formants {formants} chose {got}, clean {plain}, expected {expected:.3}"
            );
        }
    }
}

#[test]
fn streaming_under_a_warp_equals_batch() {
    let (samples, rate) = speech();
    let cfg = default_model().frontend;
    for warp in [0.8f32, 1.0, 1.17] {
        let batch = analyse_warped(&samples, rate, &cfg, warp).expect("batch");
        let mut fe =
            StreamingFrontEnd::new(rate, &cfg, Normalisation::fixed_from(&batch)).expect("stream");
        fe.set_warp(warp).expect("a valid warp");
        assert_eq!(fe.warp(), warp);
        let mut out = Vec::new();
        let mut sink = |f: &StreamFrame| out.push(f.features);
        for block in samples.chunks(128) {
            fe.push(block, &mut sink);
        }
        fe.finish(&mut sink);
        assert_eq!(out, batch.features, "warp {warp}");
    }
}

#[test]
fn the_live_estimate_converges_to_the_offline_choice_on_a_long_clip() {
    let model = default_model();
    let (samples, rate) = speech();
    for formants in [0.8, 1.25] {
        // 11.6 s: the fixture's 2.9 s with its formants moved, four times over.
        let once = warp_formants(&samples, rate, formants);
        let long: Vec<f32> = (0..4).flat_map(|_| once.iter().copied()).collect();
        // Both without the prior towards no warp: the fixture's synthetic voice is not the
        // model's speaker, and the two criteria (all 27 features offline, the 12 static cepstra
        // live) weigh the prior differently.
        let search = WarpSearch {
            criterion: WarpCriterion::Distortion,
            prior: 0.0,
            ..WarpSearch::recommended()
        };
        let offline = search_warp(&model, &long, rate, &search, &DecodeSettings::recommended())
            .expect("search")
            .0
            .warp;
        let mut fe = StreamingFrontEnd::with_priors(
            rate,
            &model.frontend,
            lipsync_hmm::decoding::realtime::adaptive(),
            model.priors.clone(),
        )
        .expect("stream");
        let settings = LiveWarpSettings {
            prior: 0.0,
            ..LiveWarpSettings::recommended()
        };
        fe.set_live_warp(settings, warp_reference(&model))
            .expect("live estimate");
        let mut warps = Vec::new();
        for block in long.chunks(128) {
            fe.push(block, &mut |_: &StreamFrame| {});
            warps.push(fe.warp());
        }
        let live = fe.warp();
        let step = 1.25f32.ln() / 5.0;
        eprintln!(
            "formants {formants}: offline {offline}, live {live} after {} switches",
            fe.live_warp_switches().unwrap_or(0)
        );
        // Within one step of the grid at the end, and already on the right side of 1 by the
        // second half of the clip.
        assert!(
            (live / offline).ln().abs() <= step * 1.01,
            "formants {formants}: offline {offline}, live {live}"
        );
        let half = &warps[warps.len() / 2..];
        assert!(
            half.iter()
                .all(|&w| (w - 1.0) * (1.0 - formants as f32) > 0.0),
            "formants {formants}: the estimate was back on the wrong side of 1 late in the clip"
        );
        fe.reset();
        assert_eq!(fe.warp(), 1.0);
    }
}

#[test]
fn bad_warps_are_refused_with_the_field_named() {
    let (samples, rate) = speech();
    let cfg = default_model().frontend;
    let mut fe = StreamingFrontEnd::new(rate, &cfg, Normalisation::Calibrate { seconds: 3.0 })
        .expect("stream");
    for bad in [0.0f32, 2.5, f32::NAN] {
        let e = fe.set_warp(bad).expect_err("refused").to_string();
        assert!(e.contains("`warp`"), "{e}");
        let e = analyse_warped(&samples, rate, &cfg, bad)
            .expect_err("refused")
            .to_string();
        assert!(e.contains("`warp`"), "{e}");
    }
    assert_eq!(fe.warp(), 1.0);
}
