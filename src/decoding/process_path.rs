//! ProcessPath: the decision taken for each line of a path.
//!
//! For a line of `L` face frames (its `4L` acoustic symbols), in order:
//! 1. score the 16 face states; keep the best (StateP, StateN);
//! 2. if the previous line ended inside sequence PrevS at position PrevT and `PrevT + L <= 5`,
//!    score that sequence's continuation `PrevT+1 .. PrevT+L`; if it beats StateP, continue it;
//! 3. else score sub-sequence `1..L` of every sequence; if the best beats StateP, start it;
//! 4. else export the best face state.
//!
//! The paper's pseudo-code ends with `PrevS <- T; PrevT <- S`, which swaps the two; here the new
//! [`Prev`] is built from (S, T) directly.

use super::{DecodeSettings, StateLines, FRAMES_PER_FACE};
use crate::model::{Model, SEQUENCE_LEN};
use serde::{Deserialize, Serialize};

/// What the previous line ended with: the paper's (PrevS, PrevT).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Prev {
    /// A silent frame (PrevT = -1), or the start of input: nothing to continue.
    Silent,
    /// Face state `n` (PrevS = -1, PrevT = n): nothing to continue.
    State(u16),
    /// Sequence `seq` up to and including 1-based position `end` (PrevS = seq, PrevT = end).
    Sequence {
        /// Sequence number.
        seq: u16,
        /// Last exported position, 1..=5.
        end: u8,
    },
}

/// The outcome of one line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineChoice {
    /// State after the line (the new PrevS, PrevT).
    pub next: Prev,
    /// Log-probability of the line's winner.
    pub score: f32,
}

/// The best face state and the best new sequence start for one window; independent of the
/// previous line, so searches compute it once per (start frame, length).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowBest {
    /// Best face state and its score (`-inf` when states may not compete on this line).
    pub state: (u16, f32),
    /// Best sequence starting at position 1 and its score.
    pub start: (u16, f32),
}

/// Scores the window-only alternatives (steps 1 and 3) of a line of `len` frames.
pub fn window_best(
    model: &Model,
    settings: &DecodeSettings,
    obs: &[[u8; 5]],
    len: usize,
) -> WindowBest {
    debug_assert_eq!(obs.len(), FRAMES_PER_FACE * len);
    let mut state = (0u16, f32::NEG_INFINITY);
    if len == 1 || settings.state_lines == StateLines::Held {
        for n in 0..model.states.len() {
            let p = model.units.score(model.state_unit(n), obs);
            if p > state.1 {
                state = (n as u16, p);
            }
        }
    }
    let mut start = (0u16, f32::NEG_INFINITY);
    for s in 0..model.sequences.len() {
        let p = model.units.score(model.sequence_unit(s, 0, len), obs);
        if p > start.1 {
            start = (s as u16, p);
        }
    }
    WindowBest { state, start }
}

/// The decision of ProcessPath for one line, given the window's best alternatives.
pub fn decide(
    model: &Model,
    prev: Prev,
    obs: &[[u8; 5]],
    len: usize,
    best: &WindowBest,
) -> LineChoice {
    let (state_n, state_p) = best.state;
    if let Prev::Sequence { seq, end } = prev {
        let end = end as usize;
        if end + len <= SEQUENCE_LEN {
            let p = model
                .units
                .score(model.sequence_unit(seq as usize, end, len), obs);
            if p >= state_p {
                return LineChoice {
                    next: Prev::Sequence {
                        seq,
                        end: (end + len) as u8,
                    },
                    score: p,
                };
            }
        }
    }
    let (seq, seq_p) = best.start;
    if seq_p >= state_p {
        return LineChoice {
            next: Prev::Sequence {
                seq,
                end: len as u8,
            },
            score: seq_p,
        };
    }
    LineChoice {
        next: Prev::State(state_n),
        score: state_p,
    }
}

/// Beyond the paper: the posterior-weighted mean of every candidate ProcessPath considered for a
/// line, instead of the single winner's shapes.
///
/// Candidates are the face states (held for the line), the sub-sequence `1..L` of every sequence
/// and, when allowed, the continuation of the previous sequence. Each gets the weight
/// `exp((score - best) / (temperature * 4L))`, so `temperature` is in nats per acoustic frame:
/// near 0 it reproduces the hard decision, larger values average more. Writes `len` shapes into
/// `out` and allocates nothing.
pub fn soft_shapes(
    model: &Model,
    settings: &DecodeSettings,
    prev: Prev,
    obs: &[[u8; 5]],
    len: usize,
    temperature: f32,
    out: &mut [crate::face::FaceShape],
) {
    let scale = 1.0 / (temperature.max(1e-6) * (FRAMES_PER_FACE * len) as f32);
    let states_allowed = len == 1 || settings.state_lines == StateLines::Held;
    let continuation = match prev {
        Prev::Sequence { seq, end } if end as usize + len <= SEQUENCE_LEN => {
            Some((seq as usize, end as usize))
        }
        _ => None,
    };
    for o in out[..len].iter_mut() {
        o.xy = [0.0; crate::face::SHAPE_DIMS];
    }
    // One pass with a running maximum: when a better score arrives, what was accumulated is
    // rescaled, so every weight stays within (0, 1] and nothing is scored twice.
    let mut best = f32::NEG_INFINITY;
    let mut total = 0.0f32;
    let mut add = |score: f32, shape_at: &dyn Fn(usize) -> crate::face::FaceShape| {
        if !score.is_finite() {
            return;
        }
        if score > best {
            let factor = if best.is_finite() {
                libm::expf((best - score) * scale)
            } else {
                0.0
            };
            total *= factor;
            for o in out[..len].iter_mut() {
                o.xy.iter_mut().for_each(|v| *v *= factor);
            }
            best = score;
        }
        let w = libm::expf((score - best) * scale);
        if w < 1e-6 {
            return;
        }
        total += w;
        for (k, o) in out[..len].iter_mut().enumerate() {
            let s = shape_at(k);
            for (a, b) in o.xy.iter_mut().zip(s.xy.iter()) {
                *a += w * b;
            }
        }
    };
    if states_allowed {
        for n in 0..model.states.len() {
            let shape = model.states[n];
            add(model.units.score(model.state_unit(n), obs), &move |_| shape);
        }
    }
    for (s, seq) in model.sequences.iter().enumerate() {
        add(
            model.units.score(model.sequence_unit(s, 0, len), obs),
            &|k| seq[k],
        );
    }
    if let Some((s, end)) = continuation {
        let seq = &model.sequences[s];
        add(
            model.units.score(model.sequence_unit(s, end, len), obs),
            &move |k| seq[end + k],
        );
    }
    if total > 0.0 {
        for o in out[..len].iter_mut() {
            o.xy.iter_mut().for_each(|v| *v /= total);
        }
    }
}
