//! Wasm half of the native-equals-wasm synthesis check (run by `npm test` through wasm-pack):
//! the browser computes the same tracks as the native fixture, bit for bit.
#![cfg(target_arch = "wasm32")]

#[path = "common/synth_case.rs"]
mod synth_case;

use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const FIXTURE: &[u8] = include_bytes!("fixtures/synth/default_model_tracks.bin");

#[wasm_bindgen_test]
fn wasm_tracks_equal_the_native_fixture_bit_for_bit() {
    let values = synth_case::synth_values();
    assert_eq!(FIXTURE.len(), 4 * values.len(), "fixture length");
    for (i, (stored, v)) in FIXTURE.chunks_exact(4).zip(&values).enumerate() {
        let stored = f32::from_le_bytes([stored[0], stored[1], stored[2], stored[3]]);
        assert!(
            stored.to_bits() == v.to_bits(),
            "value {i} differs: native {stored:e}, wasm {v:e}"
        );
    }
}
