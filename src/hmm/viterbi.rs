//! Viterbi scoring in the log domain, on compact f32 tables.

use super::model::{DiscreteHmm, HMM_STATES};
use serde::{Deserialize, Serialize};

/// A discrete left-right HMM as log-probability tables, ready for scoring.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogHmm {
    /// log P(stay in state s).
    pub log_stay: [f32; HMM_STATES],
    /// log P(move from s to s + 1); unused for the last state.
    pub log_move: [f32; HMM_STATES],
    /// log emission probabilities, row-major `[state][symbol]`.
    pub log_emit: Vec<f32>,
    /// Whether paths must end in the last state.
    pub must_end_in_last: bool,
}

impl LogHmm {
    /// Converts a probability-domain model. Zero probabilities become `-inf`.
    pub fn from_model(model: &DiscreteHmm) -> Self {
        let mut log_stay = [0.0f32; HMM_STATES];
        let mut log_move = [f32::NEG_INFINITY; HMM_STATES];
        for s in 0..HMM_STATES {
            log_stay[s] = ln(model.stay[s]);
            if s + 1 < HMM_STATES {
                log_move[s] = ln(1.0 - model.stay[s]);
            }
        }
        Self {
            log_stay,
            log_move,
            log_emit: model.emit.iter().map(|&p| ln(p)).collect(),
            must_end_in_last: model.must_end_in_last,
        }
    }

    /// Number of symbols in the alphabet.
    pub fn symbols(&self) -> usize {
        self.log_emit.len() / HMM_STATES
    }

    /// Best-path log-probability of `obs`; see [`viterbi_log`].
    pub fn score(&self, obs: impl IntoIterator<Item = u8>) -> f32 {
        viterbi_log(
            &self.log_stay,
            &self.log_move,
            &self.log_emit,
            self.symbols(),
            self.must_end_in_last,
            obs,
        )
    }
}

fn ln(p: f64) -> f32 {
    if p > 0.0 {
        libm::log(p) as f32
    } else {
        f32::NEG_INFINITY
    }
}

/// Viterbi log-probability of the best state path for `obs`.
///
/// Uses only additions and comparisons, so results are identical on every platform. Returns
/// `-inf` for an empty sequence or one that cannot reach the last state when that is required.
/// Symbols must be below `symbols` (callers quantise with a codebook of that size).
#[inline]
pub fn viterbi_log(
    log_stay: &[f32; HMM_STATES],
    log_move: &[f32; HMM_STATES],
    log_emit: &[f32],
    symbols: usize,
    must_end_in_last: bool,
    obs: impl IntoIterator<Item = u8>,
) -> f32 {
    let mut delta = [f32::NEG_INFINITY; HMM_STATES];
    let mut first = true;
    for o in obs {
        let o = o as usize;
        if first {
            delta[0] = log_emit[o];
            first = false;
            continue;
        }
        // Descending so that delta[s - 1] still holds the previous step's value.
        for s in (0..HMM_STATES).rev() {
            let stay = delta[s] + log_stay[s];
            let enter = if s > 0 {
                delta[s - 1] + log_move[s - 1]
            } else {
                f32::NEG_INFINITY
            };
            // Not `f32::max`: in wasm32 it is a call to `fmaxf` (NaN rules), 17 % of the exact
            // search's time; the tables hold no NaN, so a comparison gives the same value.
            let best = if stay >= enter { stay } else { enter };
            delta[s] = best + log_emit[s * symbols + o];
        }
    }
    if first {
        return f32::NEG_INFINITY;
    }
    if must_end_in_last {
        delta[HMM_STATES - 1]
    } else {
        delta.iter().copied().fold(f32::NEG_INFINITY, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viterbi_picks_the_best_single_path() {
        let model = DiscreteHmm {
            stay: [0.6, 0.3, 0.5, 1.0],
            emit: vec![0.7, 0.2, 0.1, 0.1, 0.8, 0.1, 0.3, 0.3, 0.4, 0.05, 0.05, 0.9],
            symbols: 3,
            must_end_in_last: true,
        };
        let log = LogHmm::from_model(&model);
        // T = 4 with end constraint: only 0-1-2-3.
        let expected = (0.7f64 * 0.4 * 0.8 * 0.7 * 0.4 * 0.5 * 0.9).ln() as f32;
        assert!((log.score([0u8, 1, 2, 2]) - expected).abs() < 1e-5);
        // T = 5: best of the four paths that insert one self-loop, computed by hand.
        let paths = [
            0.7 * 0.6 * 0.7 * 0.4 * 0.8 * 0.7 * 0.4 * 0.5 * 0.9, // 0 0 1 2 3 on obs 0 0 1 2 2
            0.7 * 0.4 * 0.1 * 0.3 * 0.8 * 0.7 * 0.4 * 0.5 * 0.9, // 0 1 1 2 3
            0.7 * 0.4 * 0.1 * 0.7 * 0.3 * 0.5 * 0.4 * 0.5 * 0.9, // 0 1 2 2 3
            0.7 * 0.4 * 0.1 * 0.7 * 0.3 * 0.5 * 0.05 * 1.0 * 0.9, // 0 1 2 3 3
        ];
        let best = paths.iter().copied().fold(0.0f64, f64::max).ln() as f32;
        assert!((log.score([0u8, 0, 1, 2, 2]) - best).abs() < 1e-5);
    }

    #[test]
    fn empty_or_unreachable_sequences_score_minus_infinity() {
        let log = LogHmm::from_model(&DiscreteHmm::uniform(2, 0.5, true));
        assert_eq!(log.score([]), f32::NEG_INFINITY);
        assert_eq!(log.score([0u8, 1]), f32::NEG_INFINITY);
        assert!(log.score([0u8, 1, 0, 1]).is_finite());
    }
}
