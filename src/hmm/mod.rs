//! Discrete left-right hidden Markov models.
//!
//! Every acoustic unit of the paper (a face state, or one sub-sequence of a face sequence) has one
//! such HMM per feature group. The models are small (4 states) and the observation sequences short
//! (4 symbols per face frame), so the code favours clarity and exact, portable arithmetic:
//! training runs in f64 with scaling; scoring runs in f32 log space with `libm`-free operations
//! (only additions and comparisons), so native and wasm agree bit for bit.

mod baum_welch;
mod model;
mod viterbi;

pub use baum_welch::{log_likelihood, train, TrainReport, TrainSettings};
pub use model::{DiscreteHmm, HmmError, HMM_STATES};
pub use viterbi::{viterbi_log, LogHmm, ViterbiState, ViterbiTables};
