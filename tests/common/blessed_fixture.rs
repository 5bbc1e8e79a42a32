//! The native halves of the native-equals-wasm checks: values computed natively must equal a
//! committed fixture bit for bit, and `LIPSYNC_BLESS=1` rewrites the fixture after a deliberate
//! change (a retrained default model).

/// Panics, naming `what` and the first differing byte, unless `values` equal the fixture at
/// `path` bit for bit; writes the fixture first when `LIPSYNC_BLESS` is set.
pub fn assert_equals_blessed_fixture(path: &str, values: &[f32], what: &str) {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    if std::env::var_os("LIPSYNC_BLESS").is_some() {
        std::fs::write(path, &bytes).expect("write fixture");
    }
    let stored = std::fs::read(path).expect("fixture present (LIPSYNC_BLESS=1 writes it)");
    assert_eq!(
        stored.len(),
        bytes.len(),
        "{what}: fixture length: the default model changed? re-bless"
    );
    let first_diff = stored.iter().zip(&bytes).position(|(a, b)| a != b);
    assert_eq!(
        first_diff, None,
        "{what} differ from the fixture at byte {first_diff:?}"
    );
}
