//! Committed fixtures of f32 values (little-endian), compared bit for bit: the wasm halves of
//! the native-equals-wasm checks.

/// The values stored in a fixture's bytes.
pub fn fixture_values(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// Panics at the first value whose bits differ between the native fixture and the wasm result.
pub fn assert_same_bits(what: &str, native: &[f32], wasm: &[f32]) {
    assert_eq!(native.len(), wasm.len(), "{what}: fixture length");
    for (i, (n, w)) in native.iter().zip(wasm).enumerate() {
        assert!(
            n.to_bits() == w.to_bits(),
            "{what}: value {i} differs: native {n:e}, wasm {w:e}"
        );
    }
}
