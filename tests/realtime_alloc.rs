//! The real-time synthesiser (front end + decoder + smoothing), as the worklet runs it, allocates
//! nothing per audio quantum after construction (a counting global allocator).
#![cfg(not(target_arch = "wasm32"))]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use lipsync_hmm::decoding::{realtime, FaceFrame, RealtimeOptions, RealtimeSynth};
use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::Normalisation;
use lipsync_hmm::model::from_bytes;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

fn note_allocation() {
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
    });
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations_in(f: impl FnOnce()) -> u64 {
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|on| on.set(true));
    f();
    COUNTING.with(|on| on.set(false));
    ALLOCATIONS.with(|n| n.get())
}

#[test]
fn realtime_synthesis_allocates_nothing_per_quantum() {
    let model = from_bytes(include_bytes!("../models/default.lsm")).expect("default model");
    let rate = 48_000;
    let samples = speech_like(rate, 3.0, 3);
    for norm in [
        realtime::adaptive(),
        Normalisation::Calibrate { seconds: 1.0 },
    ] {
        for (soft, fast) in [
            (None, false),
            (Some(0.3), false),
            (None, true),
            (Some(0.3), true),
        ] {
            // `fast`: the worklet's early faces plus onsets at any sequence position.
            let options = RealtimeOptions {
                soft_temperature: soft,
                onset_any_position: fast,
                early_faces: fast,
                ..RealtimeOptions::default()
            };
            let mut synth =
                RealtimeSynth::new(model.clone(), rate, norm.clone(), options).expect("synth");
            let mut faces = 0usize;
            let mut last = 0u64;
            let n = allocations_in(|| {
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
                "{n} allocations ({norm:?}, soft {soft:?}, fast {fast})"
            );
            assert!(faces >= 70, "only {faces} faces from 3 s");
            assert_eq!(last as usize + 1, faces);
        }
    }
}
