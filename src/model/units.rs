//! HMM tables of all units, laid out for fast scoring.

use crate::hmm::{viterbi_log, HMM_STATES};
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
    /// `[unit][state][symbol]` log emission.
    pub log_emit: Vec<f32>,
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

    /// Viterbi log-probability of unit `unit` on the symbols `obs`.
    #[inline]
    pub fn score(
        &self,
        unit: usize,
        must_end_in_last: bool,
        obs: impl IntoIterator<Item = u8>,
    ) -> f32 {
        let t = unit * HMM_STATES;
        let stay: &[f32; HMM_STATES] = self.log_stay[t..t + HMM_STATES]
            .try_into()
            .unwrap_or(&[0.0; HMM_STATES]);
        let mv: &[f32; HMM_STATES] = self.log_move[t..t + HMM_STATES]
            .try_into()
            .unwrap_or(&[0.0; HMM_STATES]);
        let e = t * self.symbols;
        viterbi_log(
            stay,
            mv,
            &self.log_emit[e..e + HMM_STATES * self.symbols],
            self.symbols,
            must_end_in_last,
            obs,
        )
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
    #[inline]
    pub fn score(&self, unit: usize, obs: &[[u8; 5]]) -> f32 {
        let mut total = 0.0f32;
        for (g, table) in self.groups.iter().enumerate() {
            total += table.score(unit, self.must_end_in_last, obs.iter().map(|o| o[g]));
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
