//! Wasm half of the native-equals-wasm check (run with
//! `wasm-pack test --headless --chrome -- --test wasm_frontend`): the fingerprints computed in
//! the browser equal the fixtures that the native test suite checks, bit for bit.
#![cfg(target_arch = "wasm32")]

use lipsync_hmm::features::synthetic::{fingerprint, fingerprint_variance, fingerprint_vtln};
use lipsync_hmm::features::{
    analyse, FrontEndConfig, Normalisation, StreamFrame, StreamingFrontEnd,
};
#[path = "common/fixture_bits.rs"]
mod fixture_bits;

use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const FIXTURE: &[u8] = include_bytes!("fixtures/frontend/fingerprint.bin");
const VARIANCE_FIXTURE: &[u8] = include_bytes!("fixtures/frontend/fingerprint_variance.bin");
const VTLN_FIXTURE: &[u8] = include_bytes!("fixtures/frontend/fingerprint_vtln.bin");

#[wasm_bindgen_test]
fn wasm_features_equal_the_native_fixture_bit_for_bit() {
    fixture_bits::assert_same_bits(
        "fingerprint",
        &fixture_bits::fixture_values(FIXTURE),
        &fingerprint(),
    );
}

#[wasm_bindgen_test]
fn wasm_variance_normalised_features_equal_the_native_fixture_bit_for_bit() {
    fixture_bits::assert_same_bits(
        "fingerprint with variance normalisation",
        &fixture_bits::fixture_values(VARIANCE_FIXTURE),
        &fingerprint_variance(),
    );
}

#[wasm_bindgen_test]
fn wasm_warped_features_and_live_warp_equal_the_native_fixture_bit_for_bit() {
    fixture_bits::assert_same_bits(
        "fingerprint under vocal-tract-length normalisation",
        &fixture_bits::fixture_values(VTLN_FIXTURE),
        &fingerprint_vtln(),
    );
}

#[wasm_bindgen_test]
fn wasm_streaming_in_worklet_quanta_equals_batch() {
    let cfg = FrontEndConfig::default();
    let rate = 44_100;
    let samples = lipsync_hmm::features::synthetic::speech_like(rate, 1.0, 77);
    let analysis = analyse(&samples, rate, &cfg).expect("analysis");
    let norm = Normalisation::fixed_from(&analysis);
    let mut front = StreamingFrontEnd::new(rate, &cfg, norm).expect("front end");
    let mut frames = Vec::new();
    let mut sink = |f: &StreamFrame| frames.push(f.features);
    for block in samples.chunks(128) {
        front.push(block, &mut sink);
    }
    front.finish(&mut sink);
    assert_eq!(frames, analysis.features);
}
