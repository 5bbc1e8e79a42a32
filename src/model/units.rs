//! HMM tables of all units, laid out for fast scoring.

use super::GROUPS;
use crate::hmm::{ViterbiState, ViterbiTables, HMM_STATES};
use serde::{Deserialize, Serialize};

/// Face frames in a sequence (the paper's 5).
pub const SEQUENCE_LEN: usize = 5;
/// Sub-sequences per sequence: 5 + 4 + 3 + 2 + 1.
pub const SUBSEQUENCES: usize = 15;

const LENGTH_OFFSETS: [usize; SEQUENCE_LEN] = [0, 5, 9, 12, 14];

/// Index (0..15) of the sub-sequence of `len` frames starting at frame `start` (0-based), in the
/// paper's order: 1, 2, 3, 4, 5, 1-2, 2-3, 3-4, 4-5, 1-2-3, ..., 1-2-3-4-5.
pub fn subsequence_index(start: usize, len: usize) -> usize {
    debug_assert!(len >= 1 && start + len <= SEQUENCE_LEN);
    LENGTH_OFFSETS[len - 1] + start
}

/// (start, len) of sub-sequence `index`, the inverse of [`subsequence_index`].
pub fn subsequence_span(index: usize) -> (usize, usize) {
    let len = LENGTH_OFFSETS
        .iter()
        .rposition(|&o| o <= index)
        .unwrap_or(0)
        + 1;
    (index - LENGTH_OFFSETS[len - 1], len)
}

/// The HMMs of one feature group for every unit, as flat log tables.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupTable {
    /// Alphabet size (codebook size of the group).
    pub symbols: usize,
    /// `[unit][state]` log self-transition.
    pub log_stay: Vec<f32>,
    /// `[unit][state]` log forward transition.
    pub log_move: Vec<f32>,
    /// `[unit][symbol][state]` log emission: symbol-major, so that scoring reads one
    /// observation's four state emissions at once (the file stores `[unit][state][symbol]`).
    pub log_emit: Vec<f32>,
}

/// Reorders each unit's emission block between `[state][symbol]` (`to_symbol_major`) and
/// `[symbol][state]` (the reverse); a partial last block is dropped (validation reports it).
pub(crate) fn transpose_emissions(
    values: &[f32],
    symbols: usize,
    to_symbol_major: bool,
) -> Vec<f32> {
    let block = HMM_STATES * symbols;
    if block == 0 {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(values.len());
    for unit in values.chunks_exact(block) {
        if to_symbol_major {
            out.extend(
                (0..symbols).flat_map(|o| (0..HMM_STATES).map(move |s| unit[s * symbols + o])),
            );
        } else {
            out.extend(
                (0..HMM_STATES).flat_map(|s| (0..symbols).map(move |o| unit[o * HMM_STATES + s])),
            );
        }
    }
    out
}

impl GroupTable {
    /// Number of units in the table.
    pub fn units(&self) -> usize {
        self.log_stay.len() / HMM_STATES
    }

    pub(crate) fn check(&self, units: usize) -> Result<(), String> {
        if self.log_stay.len() != units * HMM_STATES || self.log_move.len() != units * HMM_STATES {
            return Err(format!("transition tables do not hold {units} units"));
        }
        if self.log_emit.len() != units * HMM_STATES * self.symbols {
            return Err(format!(
                "emission table does not hold {units} units x {} symbols",
                self.symbols
            ));
        }
        if self
            .log_emit
            .iter()
            .chain(&self.log_stay)
            .any(|v| v.is_nan() || *v > 1e-3)
        {
            return Err("a log-probability is NaN or positive".into());
        }
        Ok(())
    }

    /// The tables of unit `unit` (all `-inf` when the index is outside the table).
    #[inline(always)]
    pub fn unit_tables(&self, unit: usize) -> ViterbiTables<'_> {
        const NONE: [f32; HMM_STATES] = [f32::NEG_INFINITY; HMM_STATES];
        let t = unit * HMM_STATES;
        let stay = self
            .log_stay
            .get(t..t + HMM_STATES)
            .and_then(|s| s.try_into().ok());
        let mv = self
            .log_move
            .get(t..t + HMM_STATES)
            .and_then(|s| s.try_into().ok());
        let block = HMM_STATES * self.symbols;
        let emit = self
            .log_emit
            .get(unit * block..(unit + 1) * block)
            .unwrap_or(&[]);
        ViterbiTables::new(stay.unwrap_or(&NONE), mv.unwrap_or(&NONE), emit)
    }
}

/// HMM tables of every unit for all feature groups.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnitTables {
    /// One table per feature group.
    pub groups: Vec<GroupTable>,
    /// Whether Viterbi paths must end in the last HMM state.
    pub must_end_in_last: bool,
}

impl UnitTables {
    /// Unit score: the sum over groups of the Viterbi log-probabilities (the paper's product).
    /// The groups' recursions are stepped side by side: five independent chains instead of one
    /// after the other.
    #[inline]
    pub fn score(&self, unit: usize, obs: &[[u8; GROUPS]]) -> f32 {
        let Some((first, rest)) = obs.split_first() else {
            return f32::NEG_INFINITY;
        };
        let Ok(groups) = <&[GroupTable; GROUPS]>::try_from(self.groups.as_slice()) else {
            return f32::NEG_INFINITY;
        };
        let tables: [ViterbiTables; GROUPS] = core::array::from_fn(|g| groups[g].unit_tables(unit));
        let mut states: [ViterbiState; GROUPS] =
            core::array::from_fn(|g| ViterbiState::start(&tables[g], first[g]));
        for o in rest {
            for g in 0..GROUPS {
                states[g].step(&tables[g], o[g]);
            }
        }
        let mut total = 0.0f32;
        for state in states {
            total += state.finish(self.must_end_in_last);
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsequence_numbering_follows_the_paper() {
        let mut seen = Vec::new();
        for len in 1..=SEQUENCE_LEN {
            for start in 0..=SEQUENCE_LEN - len {
                let i = subsequence_index(start, len);
                assert_eq!(subsequence_span(i), (start, len));
                seen.push(i);
            }
        }
        assert_eq!(seen, (0..SUBSEQUENCES).collect::<Vec<_>>());
        assert_eq!(subsequence_index(1, 2), 6); // "2-3"
        assert_eq!(subsequence_index(0, 5), 14); // "1-2-3-4-5"
    }
}
