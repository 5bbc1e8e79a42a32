//! Native half of the native-equals-wasm check: the fingerprints of fixed synthetic inputs must
//! equal, bit for bit, the committed fixtures that tests/wasm_frontend.rs checks in the browser.
//! Regenerate the fixtures (only after an intended change of the numbers) with
//! `LIPSYNC_BLESS_FRONTEND=1 cargo test --test frontend_determinism`.
#![cfg(not(target_arch = "wasm32"))]

use std::path::PathBuf;

use lipsync_hmm::features::synthetic::{fingerprint, fingerprint_variance, fingerprint_vtln};

#[test]
fn native_features_equal_the_committed_fixture_bit_for_bit() {
    check_fixture("fingerprint.bin", &fingerprint());
}

#[test]
fn native_variance_normalised_features_equal_the_committed_fixture_bit_for_bit() {
    check_fixture("fingerprint_variance.bin", &fingerprint_variance());
}

#[test]
fn native_warped_features_and_live_warp_equal_the_committed_fixture_bit_for_bit() {
    check_fixture("fingerprint_vtln.bin", &fingerprint_vtln());
}

fn check_fixture(name: &str, values: &[f32]) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/frontend")
        .join(name);
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    if std::env::var_os("LIPSYNC_BLESS_FRONTEND").is_some() {
        std::fs::write(&path, &bytes).expect("write fixture");
        println!("wrote {} values to {}", values.len(), path.display());
        return;
    }
    let fixture = std::fs::read(&path).expect("fixture exists");
    assert_eq!(
        fixture.len(),
        bytes.len(),
        "fixture holds {} bytes, fingerprint {}",
        fixture.len(),
        bytes.len()
    );
    let first_difference = fixture
        .chunks_exact(4)
        .zip(values)
        .position(|(stored, v)| stored != v.to_le_bytes());
    if let Some(i) = first_difference {
        let stored = f32::from_le_bytes([
            fixture[4 * i],
            fixture[4 * i + 1],
            fixture[4 * i + 2],
            fixture[4 * i + 3],
        ]);
        panic!(
            "value {i} differs: fixture {stored:e}, computed {:e}",
            values[i]
        );
    }
    assert!(values.iter().all(|v| v.is_finite()));
}
