//! Turning trained HMMs into the model's flat log tables.

use super::PreparedClip;
use crate::hmm::{DiscreteHmm, LogHmm, HMM_STATES};
use crate::model::format::log_move_from_stay;
use crate::model::{GroupTable, UnitTables};
use crate::quantise::Codebook;

/// Overall symbol distribution per group over voiced frames (add-one smoothed).
pub fn background(
    prepared: &[PreparedClip],
    symbols: &[Vec<[u8; 5]>],
    codebooks: &[Codebook],
) -> Vec<Vec<f64>> {
    codebooks
        .iter()
        .enumerate()
        .map(|(g, cb)| {
            let mut counts = vec![1.0f64; cb.len()];
            for (p, sym) in prepared.iter().zip(symbols) {
                for k in p.voiced_acoustic_frames() {
                    if let Some(o) = sym.get(k) {
                        counts[o[g] as usize] += 1.0;
                    }
                }
            }
            let total: f64 = counts.iter().sum();
            counts.iter().map(|c| c / total).collect()
        })
        .collect()
}

/// Lays out the HMMs: units are the face states first, then 15 sub-sequences per sequence.
pub fn build(
    states: &[Vec<DiscreteHmm>],
    sequences: &[Vec<Vec<DiscreteHmm>>],
    must_end_in_last: bool,
) -> UnitTables {
    let groups = states.first().map_or(0, |s| s.len());
    let all: Vec<&Vec<DiscreteHmm>> = states.iter().chain(sequences.iter().flatten()).collect();
    let tables = (0..groups)
        .map(|g| {
            let symbols = all.first().map_or(0, |u| u[g].symbols);
            let mut t = GroupTable {
                symbols,
                log_stay: Vec::with_capacity(all.len() * HMM_STATES),
                log_move: Vec::new(),
                log_emit: Vec::with_capacity(all.len() * HMM_STATES * symbols),
            };
            for unit in &all {
                let log = LogHmm::from_model(&unit[g]);
                t.log_stay.extend_from_slice(&log.log_stay);
                t.log_emit.extend_from_slice(&log.log_emit);
            }
            // As the model file rebuilds it (it stores log P(stay) only), so a trained model
            // and the same model read back decode alike.
            t.log_move = log_move_from_stay(&t.log_stay);
            t
        })
        .collect();
    UnitTables {
        groups: tables,
        must_end_in_last,
    }
}
