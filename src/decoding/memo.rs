//! Beyond the paper, for the live path's cost: what a tentative decision scored, reused by the
//! decision on the same face.
//!
//! A unit's score on a one-face window is the sum over the five feature groups of a Viterbi
//! recursion on that group's four symbols, and the groups are independent. The tentative
//! decision after a face's third frame scores every candidate on the face's first three frames
//! (as previews) and the third repeated; the decision that follows scores them on the four final
//! frames. The previews' static groups (c1..c12) nearly always quantise to the final frames'
//! symbols, so for each group whose first three symbols (or all four) are the same, the decision
//! takes the recursion's state after three symbols (or its score) from the tentative decision
//! instead of running it again. Every step is the same IEEE operation on the same values, and
//! the groups' scores are added in the same order, so the scores are bit-identical to
//! [`UnitTables::score`](crate::model::UnitTables::score).

use crate::face::FRAMES_PER_FACE;
use crate::hmm::{ViterbiState, ViterbiTables};
use crate::model::{Model, GROUPS, SEQUENCE_LEN, SUBSEQUENCES};

const _: () = assert!(
    FRAMES_PER_FACE == 4,
    "entries hold the state after three of four frames"
);

/// What one unit's recursions left after the tentative window: per group, the state after
/// three symbols and the score after four.
#[derive(Clone, Copy)]
struct Entry {
    /// The [`ScoreMemo`] generation this entry was recorded in; older entries are stale.
    generation: u32,
    after_three: [ViterbiState; GROUPS],
    scores: [f32; GROUPS],
}

/// How a decision scores its units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MemoUse {
    /// Score and remember (the tentative decision).
    Record,
    /// Reuse what was remembered for the groups whose symbols agree (the decision after it).
    Reuse,
}

/// The per-unit recursions of the last tentative decision. Covers the units a one-face window
/// scores: the face states and every one-frame sub-sequence. Allocates only in `new`.
#[derive(Clone)]
pub(crate) struct ScoreMemo {
    /// The window the entries of the current generation were recorded on.
    symbols: [[u8; GROUPS]; FRAMES_PER_FACE],
    generation: u32,
    /// Per group, how many leading symbols of the window being scored equal `symbols`.
    agree: [usize; GROUPS],
    mode: MemoUse,
    states: usize,
    entries: Vec<Option<Entry>>,
}

impl core::fmt::Debug for ScoreMemo {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ScoreMemo")
            .field("generation", &self.generation)
            .field("mode", &self.mode)
            .finish_non_exhaustive()
    }
}

impl ScoreMemo {
    /// Room for the one-face units of `model`.
    pub(crate) fn new(model: &Model) -> Self {
        Self {
            symbols: [[0; GROUPS]; FRAMES_PER_FACE],
            generation: 0,
            agree: [0; GROUPS],
            mode: MemoUse::Reuse,
            states: model.states.len(),
            entries: vec![None; model.states.len() + model.sequences.len() * SEQUENCE_LEN],
        }
    }

    /// Starts a decision on the one-face window `obs`: [`score`](Self::score) then records
    /// or reuses.
    pub(crate) fn begin(&mut self, mode: MemoUse, obs: &[[u8; GROUPS]; FRAMES_PER_FACE]) {
        self.mode = mode;
        match mode {
            MemoUse::Record => {
                if *obs != self.symbols {
                    self.symbols = *obs;
                    self.generation = self.generation.wrapping_add(1);
                }
                self.agree = [FRAMES_PER_FACE; GROUPS];
            }
            MemoUse::Reuse => {
                for (g, agree) in self.agree.iter_mut().enumerate() {
                    *agree = obs
                        .iter()
                        .zip(&self.symbols)
                        .take_while(|(a, b)| a[g] == b[g])
                        .count();
                }
            }
        }
    }

    /// The score of `unit` on the window given to [`begin`](Self::begin), `obs`: the value of
    /// `model.units.score(unit, obs)`.
    pub(crate) fn score(&mut self, model: &Model, unit: usize, obs: &[[u8; GROUPS]]) -> f32 {
        let units = &model.units;
        let slot = self.slot(unit);
        let (Some(slot), Ok(groups), Ok(obs)) = (
            slot,
            <&[_; GROUPS]>::try_from(units.groups.as_slice()),
            <&[[u8; GROUPS]; FRAMES_PER_FACE]>::try_from(obs),
        ) else {
            return units.score(unit, obs);
        };
        let tables: [ViterbiTables; GROUPS] = core::array::from_fn(|g| groups[g].unit_tables(unit));
        let end_in_last = units.must_end_in_last;
        let entry = self.entries[slot].filter(|e| e.generation == self.generation);
        match (self.mode, entry) {
            (MemoUse::Reuse, Some(entry)) => {
                let mut total = 0.0f32;
                for g in 0..GROUPS {
                    total += match self.agree[g] {
                        FRAMES_PER_FACE => entry.scores[g],
                        3 => {
                            let mut state = entry.after_three[g];
                            state.step(&tables[g], obs[3][g]);
                            state.finish(end_in_last)
                        }
                        _ => {
                            let mut state = ViterbiState::start(&tables[g], obs[0][g]);
                            for o in &obs[1..] {
                                state.step(&tables[g], o[g]);
                            }
                            state.finish(end_in_last)
                        }
                    };
                }
                total
            }
            (MemoUse::Reuse, None) => units.score(unit, obs),
            (MemoUse::Record, _) => {
                let mut states: [ViterbiState; GROUPS] =
                    core::array::from_fn(|g| ViterbiState::start(&tables[g], obs[0][g]));
                for o in &obs[1..3] {
                    for g in 0..GROUPS {
                        states[g].step(&tables[g], o[g]);
                    }
                }
                let after_three = states;
                let mut scores = [0.0f32; GROUPS];
                let mut total = 0.0f32;
                for g in 0..GROUPS {
                    states[g].step(&tables[g], obs[3][g]);
                    scores[g] = states[g].finish(end_in_last);
                    total += scores[g];
                }
                self.entries[slot] = Some(Entry {
                    generation: self.generation,
                    after_three,
                    scores,
                });
                total
            }
        }
    }

    /// The entry of `unit` when it is a face state or a one-frame sub-sequence.
    fn slot(&self, unit: usize) -> Option<usize> {
        if unit < self.states {
            return Some(unit);
        }
        let (seq, sub) = (
            (unit - self.states) / SUBSEQUENCES,
            (unit - self.states) % SUBSEQUENCES,
        );
        // One-frame sub-sequences come first, one per position (`subsequence_index`).
        let slot = self.states + seq * SEQUENCE_LEN + sub;
        (sub < SEQUENCE_LEN && slot < self.entries.len()).then_some(slot)
    }
}
