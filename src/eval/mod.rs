//! Scoring synthesised face tracks against ground truth, and the baselines they must beat.

#![cfg(not(target_arch = "wasm32"))]

pub mod baselines;
pub mod conditions;
pub mod cross_corpus;
mod metrics;
mod runner;
pub mod warp_table;

pub use conditions::Condition;
pub use metrics::{pearson, score_clip, ClipScore, ModeSummary};
pub use runner::{evaluate, EvalMode, EvalReport, EvalSettings};
