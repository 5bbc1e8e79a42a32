//! Wasm half of the native-equals-wasm synthesis check (run by `npm test` through wasm-pack):
//! the browser computes the same tracks as the native fixture, bit for bit.
#![cfg(target_arch = "wasm32")]

#[path = "common/synth_case.rs"]
mod synth_case;

#[path = "common/fixture_bits.rs"]
mod fixture_bits;

use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const FIXTURE: &[u8] = include_bytes!("fixtures/synth/default_model_tracks.bin");

#[wasm_bindgen_test]
fn wasm_tracks_equal_the_native_fixture_bit_for_bit() {
    fixture_bits::assert_same_bits(
        "tracks",
        &fixture_bits::fixture_values(FIXTURE),
        &synth_case::synth_values(),
    );
}
