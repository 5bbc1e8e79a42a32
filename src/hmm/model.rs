//! The parameters of one discrete left-right HMM.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Number of emitting states, fixed by the paper.
pub const HMM_STATES: usize = 4;

/// Problems with HMM parameters or observations.
#[derive(Debug, Error, PartialEq)]
pub enum HmmError {
    /// An observation symbol is outside the alphabet.
    #[error("observation symbol {symbol} at position {position} is outside the alphabet of {alphabet} symbols")]
    SymbolOutOfRange {
        /// The offending symbol.
        symbol: usize,
        /// Its position in the sequence.
        position: usize,
        /// Alphabet size of the model.
        alphabet: usize,
    },
    /// A sequence is too short to pass through every state of a model that must end in its last state.
    #[error("observation sequence of length {len} cannot reach the last of {states} states")]
    SequenceTooShort {
        /// Length of the sequence.
        len: usize,
        /// Number of states.
        states: usize,
    },
    /// No training sequence was given.
    #[error("no training sequences")]
    NoData,
}

/// A discrete left-right HMM in the probability domain (used for training).
///
/// The chain starts in state 0; state `s` either stays (`stay[s]`) or moves to `s + 1`
/// (`1 - stay[s]`). The last state only stays. When `must_end_in_last` is set, only paths that end
/// in the last state count, as in connected-unit level building.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscreteHmm {
    /// Self-transition probability of each state.
    pub stay: [f64; HMM_STATES],
    /// Emission probabilities, row-major `[state][symbol]`.
    pub emit: Vec<f64>,
    /// Alphabet size.
    pub symbols: usize,
    /// Whether paths must end in the last state.
    pub must_end_in_last: bool,
}

impl DiscreteHmm {
    /// A model with uniform emissions and the given self-transition probability.
    pub fn uniform(symbols: usize, stay: f64, must_end_in_last: bool) -> Self {
        let mut stays = [stay; HMM_STATES];
        stays[HMM_STATES - 1] = 1.0;
        Self {
            stay: stays,
            emit: vec![1.0 / symbols as f64; HMM_STATES * symbols],
            symbols,
            must_end_in_last,
        }
    }

    /// Initialises a model from example sequences by cutting each into `HMM_STATES` equal parts
    /// and counting symbols per part; `prior` is added to every count (a Dirichlet pseudo-count
    /// distributed by `background`, the overall symbol distribution) so unseen symbols keep mass.
    pub fn from_uniform_segmentation(
        sequences: &[&[u8]],
        symbols: usize,
        background: &[f64],
        prior: f64,
        must_end_in_last: bool,
    ) -> Result<Self, HmmError> {
        if sequences.is_empty() {
            return Err(HmmError::NoData);
        }
        let mut counts = vec![0.0f64; HMM_STATES * symbols];
        let mut occupancy = [0.0f64; HMM_STATES];
        let mut segments = [0.0f64; HMM_STATES];
        for seq in sequences {
            check_symbols(seq, symbols)?;
            let len = seq.len();
            for (t, &o) in seq.iter().enumerate() {
                let s = (t * HMM_STATES / len.max(1)).min(HMM_STATES - 1);
                counts[s * symbols + o as usize] += 1.0;
                occupancy[s] += 1.0;
            }
            for (s, seg) in segments.iter_mut().enumerate() {
                let start = s * len / HMM_STATES;
                let end = (s + 1) * len / HMM_STATES;
                if end > start {
                    *seg += 1.0;
                }
            }
        }
        let mut model = Self::uniform(symbols, 0.5, must_end_in_last);
        for s in 0..HMM_STATES {
            let total = occupancy[s] + prior;
            for k in 0..symbols {
                let bg = background.get(k).copied().unwrap_or(1.0 / symbols as f64);
                model.emit[s * symbols + k] =
                    (counts[s * symbols + k] + prior * bg) / total.max(1e-300);
            }
            if s + 1 < HMM_STATES && occupancy[s] > 0.0 {
                // Expected duration in a state = occupancy / visits; stay = 1 - 1/duration.
                let duration = (occupancy[s] / segments[s].max(1.0)).max(1.0);
                model.stay[s] = (1.0 - 1.0 / duration).clamp(0.05, 0.95);
            }
        }
        model.normalise_emissions(0.0);
        Ok(model)
    }

    /// Renormalises each emission row, after raising entries to at least `floor`.
    pub fn normalise_emissions(&mut self, floor: f64) {
        for row in self.emit.chunks_exact_mut(self.symbols) {
            let sum: f64 = row.iter().sum();
            if sum > 0.0 {
                row.iter_mut().for_each(|p| *p /= sum);
            } else {
                row.iter_mut().for_each(|p| *p = 1.0);
            }
            if floor > 0.0 {
                // Floor, then renormalise; repeat once so the floor survives renormalisation.
                for _ in 0..2 {
                    row.iter_mut().for_each(|p| *p = p.max(floor));
                    let sum: f64 = row.iter().sum();
                    row.iter_mut().for_each(|p| *p /= sum);
                }
            }
        }
    }

    /// Emission probability of `symbol` in `state`.
    #[inline]
    pub fn b(&self, state: usize, symbol: u8) -> f64 {
        self.emit[state * self.symbols + symbol as usize]
    }
}

/// Checks every symbol of a sequence against the alphabet size.
pub(crate) fn check_symbols(seq: &[u8], symbols: usize) -> Result<(), HmmError> {
    match seq.iter().position(|&o| o as usize >= symbols) {
        Some(position) => Err(HmmError::SymbolOutOfRange {
            symbol: seq[position] as usize,
            position,
            alphabet: symbols,
        }),
        None => Ok(()),
    }
}
