//! The real-time hangover: after voice, exactly `hangover_faces` silent faces are still decoded
//! as voice, and nothing else about the voicing changes.
#![cfg(not(target_arch = "wasm32"))]

use lipsync_hmm::decoding::{realtime, run_realtime, FaceFrame, RealtimeOptions, Source};
use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::model::from_bytes;

const MODEL: &[u8] = include_bytes!("../models/default.lsm");

fn voiced(hangover_faces: usize) -> Vec<bool> {
    let model = from_bytes(MODEL).expect("default model parses");
    let rate = 16_000;
    let samples = speech_like(rate, 6.0, 5);
    let options = RealtimeOptions {
        voiced_min: 1,
        hangover_faces,
        ..RealtimeOptions::default()
    };
    let frames: Vec<FaceFrame> =
        run_realtime(&model, &samples, rate, realtime::adaptive(), options).expect("real time");
    frames
        .iter()
        .map(|f| !matches!(f.source, Source::Silence))
        .collect()
}

#[test]
fn hangover_keeps_exactly_that_many_faces_after_voice() {
    let sounding = voiced(0);
    let pauses_after_voice = sounding.windows(2).filter(|w| w[0] && !w[1]).count();
    assert!(
        pauses_after_voice >= 2,
        "the signal must pause inside speech"
    );
    for hangover in [1usize, 2, 3] {
        let with = voiced(hangover);
        assert_eq!(with.len(), sounding.len());
        for (i, &v) in with.iter().enumerate() {
            let expected = (0..=hangover).any(|k| i >= k && sounding[i - k]);
            assert_eq!(v, expected, "hangover {hangover}, face {i}");
        }
    }
}
