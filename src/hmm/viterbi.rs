//! Viterbi scoring in the log domain, on compact f32 tables.

use super::model::{DiscreteHmm, HMM_STATES};
use crate::kernels::Lanes;
use serde::{Deserialize, Serialize};

/// A discrete left-right HMM as log-probability tables, ready for scoring.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogHmm {
    /// log P(stay in state s).
    pub log_stay: [f32; HMM_STATES],
    /// log P(move from s to s + 1); unused for the last state.
    pub log_move: [f32; HMM_STATES],
    /// log emission probabilities, symbol-major `[symbol][state]` (see [`viterbi_log`]).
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
            log_emit: (0..model.symbols)
                .flat_map(|o| (0..HMM_STATES).map(move |s| ln(model.emit[s * model.symbols + o])))
                .collect(),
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

/// One HMM's tables, borrowed and laid out for [`ViterbiState`].
#[derive(Clone, Copy)]
pub struct ViterbiTables<'a> {
    stay: Lanes,
    /// Lane `s` holds `log_move[s - 1]` (nothing enters state 0).
    enter_move: Lanes,
    /// Symbol-major `[symbol][state]` log emissions.
    emit: &'a [f32],
}

impl<'a> ViterbiTables<'a> {
    /// Tables of one HMM; `log_emit` is symbol-major, `[symbol][state]`, so one observation's
    /// emissions for the four states are adjacent and the recursion runs on all states at once.
    #[inline(always)]
    pub fn new(
        log_stay: &[f32; HMM_STATES],
        log_move: &[f32; HMM_STATES],
        log_emit: &'a [f32],
    ) -> Self {
        const _: () = assert!(HMM_STATES == 4, "the recursion holds one state per lane");
        Self {
            stay: Lanes::new(*log_stay),
            enter_move: Lanes::new(*log_move).shift_up(Lanes::new([f32::NEG_INFINITY; 4])),
            emit: log_emit,
        }
    }

    /// The four states' emissions of symbol `o`; `-inf` for a symbol outside the table.
    #[inline(always)]
    fn row(&self, o: u8) -> Lanes {
        let at = o as usize * HMM_STATES;
        self.emit
            .get(at..at + HMM_STATES)
            .map_or(Lanes::new([f32::NEG_INFINITY; HMM_STATES]), Lanes::load)
    }
}

/// The Viterbi recursion's best log-probability of each state after the observations so far.
///
/// Uses only additions and comparisons, so results are identical on every platform. Several
/// HMMs stepped side by side (one state each) run as independent chains the CPU overlaps.
#[derive(Clone, Copy)]
pub struct ViterbiState(Lanes);

impl ViterbiState {
    /// After the first observation `o`: paths start in state 0.
    #[inline(always)]
    pub fn start(tables: &ViterbiTables, o: u8) -> Self {
        let first = tables.row(o).to_array();
        Self(Lanes::new([
            first[0],
            f32::NEG_INFINITY,
            f32::NEG_INFINITY,
            f32::NEG_INFINITY,
        ]))
    }

    /// One more observation `o`.
    #[inline(always)]
    pub fn step(&mut self, tables: &ViterbiTables, o: u8) {
        let stayed = self.0 + tables.stay;
        let entered = self.0.shift_up(Lanes::splat(f32::NEG_INFINITY)) + tables.enter_move;
        // Not `f32::max`: in wasm32 it is a call to `fmaxf` (NaN rules); the tables hold no NaN,
        // so a comparison gives the same value.
        self.0 = stayed.max_prefer_self(entered) + tables.row(o);
    }

    /// Best-path log-probability: of the last state when paths must end there, else of any.
    #[inline(always)]
    pub fn finish(self, must_end_in_last: bool) -> f32 {
        let delta = self.0.to_array();
        if must_end_in_last {
            delta[HMM_STATES - 1]
        } else {
            delta.iter().copied().fold(f32::NEG_INFINITY, f32::max)
        }
    }
}

/// Viterbi log-probability of the best state path for `obs`.
///
/// `log_emit` is symbol-major (see [`ViterbiTables::new`]). Returns `-inf` for an empty sequence
/// or one that cannot reach the last state when that is required. Symbols must be below the
/// table's alphabet (callers quantise with a codebook of that size); an out-of-range symbol
/// scores `-inf`.
#[inline]
pub fn viterbi_log(
    log_stay: &[f32; HMM_STATES],
    log_move: &[f32; HMM_STATES],
    log_emit: &[f32],
    must_end_in_last: bool,
    obs: impl IntoIterator<Item = u8>,
) -> f32 {
    let tables = ViterbiTables::new(log_stay, log_move, log_emit);
    let mut obs = obs.into_iter();
    let Some(first) = obs.next() else {
        return f32::NEG_INFINITY;
    };
    let mut state = ViterbiState::start(&tables, first);
    for o in obs {
        state.step(&tables, o);
    }
    state.finish(must_end_in_last)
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
    fn symbols_outside_the_alphabet_score_minus_infinity() {
        let log = LogHmm::from_model(&DiscreteHmm::uniform(2, 0.5, false));
        assert!(log.score([0u8, 1, 1]).is_finite());
        assert_eq!(log.score([0u8, 2, 1]), f32::NEG_INFINITY);
        assert_eq!(log.score([7u8]), f32::NEG_INFINITY);
    }

    #[test]
    fn empty_or_unreachable_sequences_score_minus_infinity() {
        let log = LogHmm::from_model(&DiscreteHmm::uniform(2, 0.5, true));
        assert_eq!(log.score([]), f32::NEG_INFINITY);
        assert_eq!(log.score([0u8, 1]), f32::NEG_INFINITY);
        assert!(log.score([0u8, 1, 0, 1]).is_finite());
    }
}
