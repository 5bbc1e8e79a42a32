//! Any bytes into the audio decoder, as a WAV and with no hint (which also probes MP3, OGG and
//! FLAC): an error or finite mono samples at a non-zero rate.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lipsync_hmm::audio::decode_bytes;

fuzz_target!(|data: &[u8]| {
    let Some((&selector, bytes)) = data.split_first() else {
        return;
    };
    let hint = if selector & 1 == 0 { Some("wav") } else { None };
    if let Ok(audio) = decode_bytes(bytes, hint) {
        assert!(audio.sample_rate > 0);
        assert!(audio.samples.iter().all(|x| x.is_finite()));
    }
});
