//! Wasm half of the native-equals-wasm avatar check (run by `npm test` through wasm-pack): the
//! browser computes the same visemes, blend shapes and VRM weights as the native fixture.
#![cfg(target_arch = "wasm32")]

#[path = "common/avatar_case.rs"]
mod avatar_case;

#[path = "common/fixture_bits.rs"]
mod fixture_bits;

use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const FIXTURE: &[u8] = include_bytes!("fixtures/avatar/default_model_weights.bin");

#[wasm_bindgen_test]
fn wasm_avatar_weights_equal_the_native_fixture_bit_for_bit() {
    fixture_bits::assert_same_bits(
        "avatar weights",
        &fixture_bits::fixture_values(FIXTURE),
        &avatar_case::avatar_values(),
    );
}
