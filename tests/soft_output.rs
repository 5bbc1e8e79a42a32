//! The real-time decoder's soft output reuses the scores of the decision; it must give exactly
//! the shapes (and the decision) of scoring every candidate again.
#![cfg(not(target_arch = "wasm32"))]

use std::path::Path;

use lipsync_hmm::decoding::process_path::{
    continuation_score, decide, decide_scored, soft_shapes, soft_shapes_scored, window_best,
    window_best_scored, Prev, WindowScores,
};
use lipsync_hmm::decoding::{DecodeSettings, FRAMES_PER_FACE};
use lipsync_hmm::face::FaceShape;
use lipsync_hmm::model::{from_bytes, Model};

/// The committed default model: without it the tests fail (it is part of the repository).
fn model() -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default.lsm");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    from_bytes(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn reused_scores_give_the_same_soft_shapes_bit_for_bit() {
    let model = model();
    let settings = DecodeSettings {
        search_range: 1,
        max_levels: 1,
        part_frames: 1,
        ..DecodeSettings::default()
    };
    let sizes: Vec<u32> = model.codebooks.iter().map(|c| c.len() as u32).collect();
    let mut scores = WindowScores::new(&model);
    let mut seed: u32 = 7;
    let mut next = |n: u32| {
        seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
        (seed >> 8) % n
    };
    let mut continued = 0;
    for round in 0..400 {
        let mut window = [[0u8; 5]; FRAMES_PER_FACE];
        for frame in &mut window {
            for (g, s) in frame.iter_mut().enumerate() {
                *s = next(sizes[g]) as u8;
            }
        }
        let prev = match round % 4 {
            0 => Prev::Silent,
            1 => Prev::State(next(model.states.len() as u32) as u16),
            _ => Prev::Sequence {
                seq: next(model.sequences.len() as u32) as u16,
                end: 1 + next(5) as u8,
            },
        };
        let best = window_best(&model, &settings, &window, 1);
        assert_eq!(
            window_best_scored(&model, &settings, &window, 1, &mut scores),
            best
        );
        let continuation = continuation_score(&model, prev, &window, 1);
        continued += usize::from(continuation.is_some());
        assert_eq!(
            decide_scored(prev, 1, &best, continuation),
            decide(&model, prev, &window, 1, &best)
        );
        for t in [0.05f32, 0.3, 2.0] {
            let mut fresh = [FaceShape::default(); 1];
            let mut reused = [FaceShape::default(); 1];
            soft_shapes(&model, &settings, prev, &window, 1, t, &mut fresh);
            soft_shapes_scored(&model, prev, &scores, continuation, 1, t, &mut reused);
            assert_eq!(fresh[0].xy, reused[0].xy, "round {round}, temperature {t}");
        }
    }
    assert!(
        continued > 100,
        "continuations were exercised ({continued})"
    );
}
