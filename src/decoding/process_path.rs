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
use crate::face::{FaceShape, SHAPE_DIMS};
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
    let mut unit_score = |unit| model.units.score(unit, obs);
    score_window(
        model,
        settings,
        obs,
        len,
        &mut unit_score,
        |_, _| {},
        |_, _| {},
    )
}

/// Every candidate score of one window, kept so that the soft output can reuse them.
/// Allocated once per decoder ([`WindowScores::new`]); filling it allocates nothing.
#[derive(Clone, Debug)]
pub struct WindowScores {
    /// Score of each face state, `-inf` when states may not compete on the line.
    pub states: Vec<f32>,
    /// Score of each sequence's sub-sequence `1..L`.
    pub starts: Vec<f32>,
    /// One-frame windows after silence, with onsets at any position
    /// ([`best_onset_start`]): score of frame `p` of sequence `s` at `s * SEQUENCE_LEN + p`.
    pub onset_starts: Vec<f32>,
}

impl WindowScores {
    /// Room for the states and sequences of `model`.
    pub fn new(model: &Model) -> Self {
        Self {
            states: vec![f32::NEG_INFINITY; model.states.len()],
            starts: vec![f32::NEG_INFINITY; model.sequences.len()],
            onset_starts: vec![f32::NEG_INFINITY; model.sequences.len() * SEQUENCE_LEN],
        }
    }
}

/// [`window_best`], keeping every score in `scores` (sized by [`WindowScores::new`] for this
/// model).
pub fn window_best_scored(
    model: &Model,
    settings: &DecodeSettings,
    obs: &[[u8; 5]],
    len: usize,
    scores: &mut WindowScores,
) -> WindowBest {
    let mut unit_score = |unit| model.units.score(unit, obs);
    window_best_scored_by(model, settings, obs, len, scores, &mut unit_score)
}

/// [`window_best_scored`] with each unit's score on `obs` from `unit_score` (which must give
/// `model.units.score(unit, obs)`).
pub(crate) fn window_best_scored_by(
    model: &Model,
    settings: &DecodeSettings,
    obs: &[[u8; 5]],
    len: usize,
    scores: &mut WindowScores,
    unit_score: &mut impl FnMut(usize) -> f32,
) -> WindowBest {
    scores
        .states
        .iter_mut()
        .for_each(|p| *p = f32::NEG_INFINITY);
    let WindowScores { states, starts, .. } = scores;
    score_window(
        model,
        settings,
        obs,
        len,
        unit_score,
        |n, p| {
            if let Some(slot) = states.get_mut(n) {
                *slot = p;
            }
        },
        |s, p| {
            if let Some(slot) = starts.get_mut(s) {
                *slot = p;
            }
        },
    )
}

fn score_window(
    model: &Model,
    settings: &DecodeSettings,
    obs: &[[u8; 5]],
    len: usize,
    unit_score: &mut impl FnMut(usize) -> f32,
    mut on_state: impl FnMut(usize, f32),
    mut on_start: impl FnMut(usize, f32),
) -> WindowBest {
    debug_assert_eq!(obs.len(), FRAMES_PER_FACE * len);
    let mut state = (0u16, f32::NEG_INFINITY);
    if len == 1 || settings.state_lines == StateLines::Held {
        for n in 0..model.states.len() {
            let p = unit_score(model.state_unit(n));
            on_state(n, p);
            if p > state.1 {
                state = (n as u16, p);
            }
        }
    }
    let mut start = (0u16, f32::NEG_INFINITY);
    for s in 0..model.sequences.len() {
        let p = unit_score(model.sequence_unit(s, 0, len));
        on_start(s, p);
        if p > start.1 {
            start = (s as u16, p);
        }
    }
    WindowBest { state, start }
}

/// Beyond the paper, for a faster onset: the best one-frame start at any position of any
/// sequence, as (sequence, 0-based position, score). The paper starts a sequence at its first
/// frame, and sequences begin where speech began, nearly closed; a sound that is already open
/// when its first face is decoded is matched better by a later frame. Needs `scores` filled by
/// [`window_best_scored`] on the same one-frame window (position 0 is reused from it); writes
/// every position's score into `scores.onset_starts`. Allocates nothing.
pub fn best_onset_start(
    model: &Model,
    obs: &[[u8; 5]],
    scores: &mut WindowScores,
) -> (u16, u8, f32) {
    let mut unit_score = |unit| model.units.score(unit, obs);
    best_onset_start_by(model, obs, scores, &mut unit_score)
}

/// [`best_onset_start`] with each unit's score on `obs` from `unit_score` (which must give
/// `model.units.score(unit, obs)`).
pub(crate) fn best_onset_start_by(
    model: &Model,
    obs: &[[u8; 5]],
    scores: &mut WindowScores,
    unit_score: &mut impl FnMut(usize) -> f32,
) -> (u16, u8, f32) {
    debug_assert_eq!(obs.len(), FRAMES_PER_FACE);
    let mut best = (0u16, 0u8, f32::NEG_INFINITY);
    let WindowScores {
        starts,
        onset_starts,
        ..
    } = scores;
    for (s, row) in onset_starts
        .chunks_exact_mut(SEQUENCE_LEN)
        .enumerate()
        .take(model.sequences.len())
    {
        for (p, slot) in row.iter_mut().enumerate() {
            *slot = match (p, starts.get(s)) {
                (0, Some(&first)) => first,
                _ => unit_score(model.sequence_unit(s, p, 1)),
            };
            if *slot > best.2 {
                best = (s as u16, p as u8, *slot);
            }
        }
    }
    best
}

/// [`soft_shapes_scored`] for a one-frame window after silence with onsets at any position:
/// the candidates are the face states and every frame of every sequence
/// ([`best_onset_start`] filled `scores.onset_starts`).
pub fn soft_shapes_onset(
    model: &Model,
    scores: &WindowScores,
    temperature: f32,
    out: &mut [FaceShape],
) {
    let mut mix = SoftMix::new(out, 1, temperature);
    for (shape, &p) in model.states.iter().zip(&scores.states) {
        mix.add(p, &move |_| *shape);
    }
    for (seq, row) in model
        .sequences
        .iter()
        .zip(scores.onset_starts.chunks_exact(SEQUENCE_LEN))
    {
        for (shape, &p) in seq.iter().zip(row) {
            mix.add(p, &move |_| *shape);
        }
    }
    mix.finish();
}

/// Score of continuing the previous line's sequence over the next `len` frames, when ProcessPath
/// considers it (the previous line ended inside a sequence with room for `len` more frames).
pub fn continuation_score(model: &Model, prev: Prev, obs: &[[u8; 5]], len: usize) -> Option<f32> {
    continuation_score_by(model, prev, len, &mut |unit| model.units.score(unit, obs))
}

/// [`continuation_score`] with the unit's score from `unit_score` (which must give
/// `model.units.score(unit, obs)`).
pub(crate) fn continuation_score_by(
    model: &Model,
    prev: Prev,
    len: usize,
    unit_score: &mut impl FnMut(usize) -> f32,
) -> Option<f32> {
    match prev {
        Prev::Sequence { seq, end } if end as usize + len <= SEQUENCE_LEN => Some(unit_score(
            model.sequence_unit(seq as usize, end as usize, len),
        )),
        _ => None,
    }
}

/// The decision of ProcessPath for one line, given the window's best alternatives.
pub fn decide(
    model: &Model,
    prev: Prev,
    obs: &[[u8; 5]],
    len: usize,
    best: &WindowBest,
) -> LineChoice {
    decide_scored(prev, len, best, continuation_score(model, prev, obs, len))
}

/// [`decide`] with the continuation already scored ([`continuation_score`]).
pub fn decide_scored(
    prev: Prev,
    len: usize,
    best: &WindowBest,
    continuation: Option<f32>,
) -> LineChoice {
    let (state_n, state_p) = best.state;
    if let (Prev::Sequence { seq, end }, Some(p)) = (prev, continuation) {
        if p >= state_p {
            return LineChoice {
                next: Prev::Sequence {
                    seq,
                    end: end + len as u8,
                },
                score: p,
            };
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
    out: &mut [FaceShape],
) {
    let states_allowed = len == 1 || settings.state_lines == StateLines::Held;
    let mut mix = SoftMix::new(out, len, temperature);
    if states_allowed {
        for n in 0..model.states.len() {
            let shape = model.states[n];
            mix.add(model.units.score(model.state_unit(n), obs), &move |_| shape);
        }
    }
    for (s, seq) in model.sequences.iter().enumerate() {
        mix.add(
            model.units.score(model.sequence_unit(s, 0, len), obs),
            &|k| seq[k],
        );
    }
    if let Prev::Sequence { seq, end } = prev {
        if let Some(p) = continuation_score(model, prev, obs, len) {
            let (seq, end) = (&model.sequences[seq as usize], end as usize);
            mix.add(p, &move |k| seq[end + k]);
        }
    }
    mix.finish();
}

/// [`soft_shapes`] from the scores the decision already computed: `scores` from
/// [`window_best_scored`] on the same window and `continuation` from [`continuation_score`].
/// Gives the same shapes bit for bit, without scoring any candidate again.
pub fn soft_shapes_scored(
    model: &Model,
    prev: Prev,
    scores: &WindowScores,
    continuation: Option<f32>,
    len: usize,
    temperature: f32,
    out: &mut [FaceShape],
) {
    let mut mix = SoftMix::new(out, len, temperature);
    // States that did not compete were left at -inf, which `add` skips.
    for (shape, &p) in model.states.iter().zip(&scores.states) {
        mix.add(p, &move |_| *shape);
    }
    for (seq, &p) in model.sequences.iter().zip(&scores.starts) {
        mix.add(p, &|k| seq[k]);
    }
    if let (Prev::Sequence { seq, end }, Some(p)) = (prev, continuation) {
        let (seq, end) = (&model.sequences[seq as usize], end as usize);
        mix.add(p, &move |k| seq[end + k]);
    }
    mix.finish();
}

/// Candidates weighing less than this (relative to the best) are left out of the soft output.
const NEGLIGIBLE_WEIGHT: f32 = 1e-6;
/// An exponent whose weight is surely below [`NEGLIGIBLE_WEIGHT`].
const NEGLIGIBLE_EXPONENT: f32 = -14.0;

/// The running posterior-weighted sum of [`soft_shapes`].
struct SoftMix<'a> {
    out: &'a mut [FaceShape],
    scale: f32,
    best: f32,
    total: f32,
}

impl<'a> SoftMix<'a> {
    fn new(out: &'a mut [FaceShape], len: usize, temperature: f32) -> Self {
        let out = &mut out[..len];
        for o in out.iter_mut() {
            o.xy = [0.0; SHAPE_DIMS];
        }
        Self {
            out,
            scale: 1.0 / (temperature.max(1e-6) * (FRAMES_PER_FACE * len) as f32),
            best: f32::NEG_INFINITY,
            total: 0.0,
        }
    }

    /// One pass with a running maximum: when a better score arrives, what was accumulated is
    /// rescaled, so every weight stays within (0, 1] and nothing is scored twice.
    fn add(&mut self, score: f32, shape_at: &dyn Fn(usize) -> FaceShape) {
        if !score.is_finite() {
            return;
        }
        if score > self.best {
            let factor = if self.best.is_finite() {
                libm::expf((self.best - score) * self.scale)
            } else {
                0.0
            };
            self.total *= factor;
            for o in self.out.iter_mut() {
                o.xy.iter_mut().for_each(|v| *v *= factor);
            }
            self.best = score;
        }
        let exponent = (score - self.best) * self.scale;
        // Below this exponent the weight is under `NEGLIGIBLE_WEIGHT` whatever the rounding of
        // `expf` (e^-14 = 8.3e-7): most candidates end here without an exponential.
        if exponent < NEGLIGIBLE_EXPONENT {
            return;
        }
        let w = libm::expf(exponent);
        if w < NEGLIGIBLE_WEIGHT {
            return;
        }
        self.total += w;
        for (k, o) in self.out.iter_mut().enumerate() {
            let s = shape_at(k);
            for (a, b) in o.xy.iter_mut().zip(s.xy.iter()) {
                *a += w * b;
            }
        }
    }

    fn finish(self) {
        if self.total > 0.0 {
            for o in self.out.iter_mut() {
                o.xy.iter_mut().for_each(|v| *v /= self.total);
            }
        }
    }
}
