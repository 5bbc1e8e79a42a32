//! Native half of the native-equals-wasm synthesis check: the tracks of the default model on a
//! fixed signal equal the committed fixture bit for bit. After retraining the default model,
//! regenerate the fixture with `LIPSYNC_BLESS=1 cargo test --test synth_native`.
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/blessed_fixture.rs"]
mod blessed_fixture;
#[path = "common/synth_case.rs"]
mod synth_case;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/synth/default_model_tracks.bin"
);

#[test]
fn native_tracks_equal_the_fixture_bit_for_bit() {
    blessed_fixture::assert_equals_blessed_fixture(FIXTURE, &synth_case::synth_values(), "tracks");
}
