//! The streaming front end allocates nothing after construction (a counting global allocator).
#![cfg(not(target_arch = "wasm32"))]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::{FrontEndConfig, Normalisation, StreamFrame, StreamingFrontEnd};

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
fn push_finish_and_reset_allocate_nothing() {
    let rate = 48_000;
    let samples = speech_like(rate, 3.0, 1);
    let modes = [
        Normalisation::Fixed {
            means: [0.0; 13],
            threshold: -9.0,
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
            let count = allocations_in(|| {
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
