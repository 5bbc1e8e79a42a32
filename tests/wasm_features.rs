//! The wasm export of the front end (`wasm::features::FeatureExtractor`, which the benchmarks
//! time) gives the native front end's features bit for bit: run with
//! `wasm-pack test --headless --chrome -- --test wasm_features`. The native numbers are the
//! committed fingerprint (`features::synthetic::fingerprint`), which
//! tests/frontend_determinism.rs checks natively.
#![cfg(target_arch = "wasm32")]

use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::{FEATURE_DIMS, RAW_DIMS};
use lipsync_hmm::wasm::features::FeatureExtractor;
#[path = "common/fixture_bits.rs"]
mod fixture_bits;

use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const FIXTURE: &[u8] = include_bytes!("fixtures/frontend/fingerprint.bin");

/// The fingerprint's inputs, in its order: 1 s of the speech-like signal, 100 frames each.
const CASES: [(u32, u64); 2] = [(22_050, 2024), (48_000, 2025)];
const FRAMES: usize = 100;
/// Time constant of the fingerprint's adaptive streaming normalisation.
const ADAPTIVE_SECONDS: f32 = 0.5;

#[wasm_bindgen_test]
fn exported_batch_and_streaming_features_equal_the_native_front_end() {
    let fixture = fixture_bits::fixture_values(FIXTURE);
    // Per rate: threshold, means, raw frames, batch features, streaming features.
    let per_case = 1 + RAW_DIMS + FRAMES * (RAW_DIMS + 2 * FEATURE_DIMS);
    assert_eq!(fixture.len(), CASES.len() * per_case, "fixture length");
    for (case, (rate, seed)) in CASES.into_iter().enumerate() {
        let batch_at = case * per_case + 1 + RAW_DIMS + FRAMES * RAW_DIMS;
        let stream_at = batch_at + FRAMES * FEATURE_DIMS;
        let native_batch = &fixture[batch_at..stream_at];
        let native_stream = &fixture[stream_at..stream_at + FRAMES * FEATURE_DIMS];

        let mut ex = FeatureExtractor::new(rate, None, Some(ADAPTIVE_SECONDS)).expect("extractor");
        ex.set_samples(&speech_like(rate, 1.0, seed));
        assert_eq!(ex.batch().expect("batch"), FRAMES);
        fixture_bits::assert_same_bits(
            &format!("batch at {rate} Hz"),
            native_batch,
            &ex.batch_features().expect("batch"),
        );
        assert_eq!(ex.streaming(128).expect("streaming"), FRAMES);
        fixture_bits::assert_same_bits(
            &format!("streaming at {rate} Hz"),
            native_stream,
            &ex.streaming_features(128).expect("streaming"),
        );
    }
}
