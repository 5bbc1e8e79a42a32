//! Any bytes into the model parser: an error or a model that passes its own validation and
//! survives a round trip; never a panic or an unbounded allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lipsync_hmm::model::{from_bytes, to_bytes};

fuzz_target!(|data: &[u8]| {
    if let Ok(model) = from_bytes(data) {
        let again = to_bytes(&model, false).expect("a parsed model serialises");
        assert_eq!(from_bytes(&again).as_ref(), Ok(&model));
    }
});
