//! Native half of the native-equals-wasm synthesis check: the tracks of the default model on a
//! fixed signal equal the committed fixture bit for bit. After retraining the default model,
//! regenerate the fixture with `LIPSYNC_BLESS=1 cargo test --test synth_native`.
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/synth_case.rs"]
mod synth_case;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/synth/default_model_tracks.bin"
);

#[test]
fn native_tracks_equal_the_fixture_bit_for_bit() {
    let values = synth_case::synth_values();
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    if std::env::var_os("LIPSYNC_BLESS").is_some() {
        std::fs::write(FIXTURE, &bytes).expect("write fixture");
    }
    let stored = std::fs::read(FIXTURE).expect("fixture present (LIPSYNC_BLESS=1 writes it)");
    assert_eq!(
        stored.len(),
        bytes.len(),
        "fixture length: the default model changed? re-bless"
    );
    let first_diff = stored.iter().zip(&bytes).position(|(a, b)| a != b);
    assert_eq!(
        first_diff, None,
        "tracks differ from the fixture at byte {first_diff:?}"
    );
}
