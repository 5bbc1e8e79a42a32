//! Shared by the benches: the AudioWorklet's render quantum, and the streaming front end run in
//! quanta of it.

use std::hint::black_box;

use lipsync_hmm::features::{StreamFrame, StreamingFrontEnd};

/// The AudioWorklet's render quantum.
pub const QUANTUM: usize = 128;

/// Streams `samples` through `front` in render quanta (and flushes it); returns the number of
/// feature frames produced.
pub fn stream_in_quanta(front: &mut StreamingFrontEnd, samples: &[f32]) -> usize {
    let mut frames = 0;
    let mut sink = |f: &StreamFrame| {
        frames += 1;
        black_box(f);
    };
    for block in samples.chunks(QUANTUM) {
        front.push(block, &mut sink);
    }
    front.finish(&mut sink);
    frames
}
