//! The streaming front end allocates nothing after construction (a counting global allocator).
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::{FrontEndConfig, Normalisation, StreamFrame, StreamingFrontEnd};

#[test]
fn push_finish_and_reset_allocate_nothing() {
    let rate = 48_000;
    let samples = speech_like(rate, 3.0, 1);
    let modes = [
        Normalisation::Fixed {
            means: [0.0; 13],
            threshold: -9.0,
            scales: [1.0; 13],
        },
        Normalisation::Calibrate { seconds: 1.0 },
        Normalisation::Adaptive {
            time_constant_s: 1.0,
        },
    ];
    for causal in [false, true] {
        let cfg = FrontEndConfig {
            causal_deltas: causal,
            ..FrontEndConfig::default()
        };
        for norm in modes.clone() {
            let mut front = StreamingFrontEnd::new(rate, &cfg, norm.clone()).expect("front end");
            let mut frames = 0u64;
            let mut checksum = 0.0f32;
            let count = counting_alloc::allocations_in(|| {
                let mut sink = |f: &StreamFrame| {
                    frames += 1;
                    checksum += f.features[3];
                };
                for block in samples.chunks(128) {
                    front.push(block, &mut sink);
                }
                front.finish(&mut sink);
                front.reset();
                front.push(&samples[..4_800], &mut sink);
            });
            assert_eq!(count, 0, "{norm:?}, causal {causal}: {count} allocations");
            // 3 s give 300 frames; 0.1 s more complete 9 windows, 7 of them past the lookahead.
            assert_eq!(frames, 300 + 7 + u64::from(causal) * 2);
            assert!(checksum.is_finite());
        }
    }
}

#[test]
fn the_live_warp_estimate_allocates_nothing_and_switches() {
    use lipsync_hmm::features::LiveWarpSettings;
    let rate = 48_000;
    // The estimate must move for the test to cover switching: codewords from a formant-warped
    // copy of the signal pull it away from no warp.
    let samples = speech_like(rate, 6.0, 1);
    let cfg = FrontEndConfig::default();
    let warped = lipsync_hmm::audio::transform::warp_formants(&samples, rate, 1.2);
    let reference_frames = lipsync_hmm::features::analyse(&warped, rate, &cfg).expect("analysis");
    let reference = lipsync_hmm::features::synthetic::warp_reference_from(&reference_frames, 7);
    let settings = LiveWarpSettings {
        min_frames: 5,
        prior: 0.0,
        margin: 0.0,
        ..LiveWarpSettings::recommended()
    };
    for norm in [
        Normalisation::Calibrate { seconds: 1.0 },
        Normalisation::Adaptive {
            time_constant_s: 1.0,
        },
    ] {
        let mut front = StreamingFrontEnd::new(rate, &cfg, norm.clone()).expect("front end");
        front
            .set_live_warp(settings.clone(), reference.clone())
            .expect("live estimate");
        let mut checksum = 0.0f32;
        let count = counting_alloc::allocations_in(|| {
            let mut sink = |f: &StreamFrame| checksum += f.features[3];
            for block in samples.chunks(128) {
                front.push(block, &mut sink);
            }
            front.finish(&mut sink);
        });
        assert_eq!(count, 0, "{norm:?}: {count} allocations");
        assert!(
            front.live_warp_switches().unwrap_or(0) > 0,
            "{norm:?}: never switched"
        );
        let count = counting_alloc::allocations_in(|| {
            front.reset();
            front.push(&samples[..4_800], &mut |f: &StreamFrame| {
                checksum += f.features[3]
            });
        });
        assert_eq!(count, 0, "{norm:?}: {count} allocations after reset");
        assert!(checksum.is_finite());
    }
}
