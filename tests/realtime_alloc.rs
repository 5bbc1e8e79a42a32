//! The real-time synthesiser (front end + decoder + smoothing), as the worklet runs it, allocates
//! nothing per audio quantum after construction (a counting global allocator).
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

use lipsync_hmm::decoding::{
    realtime, FaceFrame, FaceKind, LiveFace, RealtimeOptions, RealtimeSynth,
};
use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::Normalisation;
use lipsync_hmm::model::from_bytes;

#[test]
fn realtime_synthesis_allocates_nothing_per_quantum() {
    let model = from_bytes(include_bytes!("../models/default.lsm")).expect("default model");
    assert!(
        model.refiners.realtime.is_some(),
        "the default model has a real-time refiner"
    );
    let rate = 48_000;
    let samples = speech_like(rate, 3.0, 3);
    for norm in [
        realtime::adaptive(),
        Normalisation::Calibrate { seconds: 1.0 },
    ] {
        for (soft, fast, refine) in [
            (None, false, false),
            (Some(0.3), false, false),
            (None, true, false),
            (Some(0.3), true, false),
            (Some(0.3), true, true),
        ] {
            // `fast`: the worklet's early faces plus onsets at any sequence position;
            // `refine`: the model's real-time refiner, as the microphone demo runs it.
            let options = RealtimeOptions {
                soft_temperature: soft,
                onset_any_position: fast,
                early_faces: fast,
                refine,
                ..RealtimeOptions::default()
            };
            let mut synth =
                RealtimeSynth::new(model.clone(), rate, norm.clone(), options).expect("synth");
            let mut faces = 0usize;
            let mut last = 0u64;
            let n = counting_alloc::allocations_in(|| {
                for block in samples.chunks(128) {
                    synth.push(block, &mut |f: &FaceFrame| {
                        faces += 1;
                        last = f.index;
                    });
                }
                synth.reset();
            });
            assert_eq!(
                n, 0,
                "{n} allocations ({norm:?}, soft {soft:?}, fast {fast}, refine {refine})"
            );
            assert!(faces >= 70, "only {faces} faces from 3 s");
            assert_eq!(last as usize + 1, faces);
        }
    }
}

#[test]
fn the_live_stream_with_provisional_faces_allocates_nothing_per_quantum() {
    let model = from_bytes(include_bytes!("../models/default.lsm")).expect("default model");
    assert!(
        model.provisional.is_some() && model.priors.is_some(),
        "the default model has provisional-face maps and stream priors"
    );
    let rate = 48_000;
    let samples = speech_like(rate, 3.0, 3);
    for norm in [
        realtime::adaptive(),
        Normalisation::Calibrate { seconds: 1.0 },
        Normalisation::WaitingCalibration { seconds: 1.0 },
    ] {
        for early in [true, false] {
            let options = RealtimeOptions {
                early_faces: early,
                ..RealtimeOptions::live()
            };
            let mut synth =
                RealtimeSynth::new(model.clone(), rate, norm.clone(), options).expect("synth");
            let (mut decisions, mut provisional) = (0usize, 0usize);
            let n = counting_alloc::allocations_in(|| {
                for block in samples.chunks(128) {
                    synth.push_live(block, &mut |f: &LiveFace| match f.kind {
                        FaceKind::Decision => decisions += 1,
                        FaceKind::Provisional => provisional += 1,
                    });
                }
                synth.reset();
            });
            assert_eq!(n, 0, "{n} allocations ({norm:?}, early faces {early})");
            assert!(decisions >= 70, "only {decisions} decisions from 3 s");
            assert!(
                provisional + 3 >= 3 * decisions,
                "{provisional} provisional faces"
            );
        }
    }
}
