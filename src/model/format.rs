//! The `.lsm` model file: a small header, a postcard payload and a CRC-32.
//!
//! Layout (little-endian): `b"LSM\x1a"` | format version `u16` | payload length `u32` | payload |
//! CRC-32 of the payload `u32`. The payload is a postcard-encoded [`StoredModel`]: the [`Model`]
//! with its emission tables quantised to 8 bits (see `docs/model-format.md`).

use super::units::transpose_emissions;
use super::{FaceLayout, GroupTable, Model, Provenance, UnitTables, SEQUENCE_LEN};
use crate::face::FaceShape;
use crate::features::{FrontEndConfig, MeanScope, SilenceConfig, StreamPriors, RAW_DIMS};
use crate::hmm::HMM_STATES;
use crate::quantise::Codebook;
use crate::refine::{ProvisionalFaces, Refiners};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// File signature.
pub const MAGIC: [u8; 4] = *b"LSM\x1a";
/// Format version written by this build; files with a higher version are refused.
pub const FORMAT_VERSION: u16 = 5;
const HEADER_LEN: usize = 4 + 2 + 4;
const CRC_LEN: usize = 4;

/// Why a model could not be read or is unusable.
#[derive(Debug, Error, PartialEq)]
pub enum ModelError {
    /// The data does not start with the model signature.
    #[error("not a lipsync-hmm model (the file does not start with the LSM signature)")]
    NotAModel,
    /// Written by a newer version of lipsync-hmm.
    #[error("model format version {found} is newer than this build supports ({supported}); update lipsync-hmm")]
    NewerVersion {
        /// Version in the file.
        found: u16,
        /// Highest version this build reads.
        supported: u16,
    },
    /// The file ends early.
    #[error("model file is truncated: {expected} bytes expected, {actual} present")]
    Truncated {
        /// Bytes the header announces.
        expected: usize,
        /// Bytes present.
        actual: usize,
    },
    /// The checksum does not match the payload.
    #[error("model file is corrupted (checksum {found:08x}, expected {expected:08x})")]
    Corrupted {
        /// Checksum stored in the file.
        expected: u32,
        /// Checksum of the payload read.
        found: u32,
    },
    /// The payload does not decode.
    #[error("model payload does not decode: {0}")]
    Decode(String),
    /// The model decodes but its parts do not fit together.
    #[error("model is inconsistent: {0}")]
    Inconsistent(String),
}

/// Emission log-probabilities of one group, stored either exactly or as 8-bit levels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum StoredEmissions {
    /// Exact f32 values.
    Exact(Vec<f32>),
    /// `value = level / 255 * lowest`, where `lowest` is the most negative log-probability.
    Levels {
        /// The most negative log-probability in the table (maps to level 255).
        lowest: f32,
        /// One level per table entry.
        levels: Vec<u8>,
    },
}

/// Log self-transition probabilities of one group (version 5), stored either exactly or as
/// 16-bit levels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum StoredStay {
    /// Exact f32 values.
    Exact(Vec<f32>),
    /// `value = level / 65534 * lowest` for levels up to 65534 (`lowest` the most negative
    /// finite value); [`STAY_NEVER`] is `-inf` (a state that always moves on).
    Levels {
        /// The most negative finite log-probability (level 65534).
        lowest: f32,
        /// One level per `[unit][state]`.
        levels: Vec<u16>,
    },
}

/// The level of a log self-transition of `-inf`.
pub const STAY_NEVER: u16 = u16::MAX;

/// One group's tables as stored (version 5): log P(move on) is not stored, it is
/// `ln(1 - P(stay))` ([`log_move_from_stay`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredGroup {
    symbols: u16,
    log_stay: StoredStay,
    emissions: StoredEmissions,
}

/// One group's tables as versions 1-4 store them: with log P(move on) as well.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct StoredGroupV4 {
    symbols: u16,
    log_stay: Vec<f32>,
    log_move: Vec<f32>,
    emissions: StoredEmissions,
}

/// A stored group as the decoder's tables.
trait IntoTable {
    fn into_table(self) -> GroupTable;
}

impl IntoTable for StoredGroup {
    fn into_table(self) -> GroupTable {
        let log_stay = dequantise_stay(&self.log_stay);
        GroupTable {
            symbols: self.symbols as usize,
            log_move: log_move_from_stay(&log_stay),
            log_stay,
            log_emit: transpose_emissions(
                &dequantise(&self.emissions),
                self.symbols as usize,
                true,
            ),
        }
    }
}

impl IntoTable for StoredGroupV4 {
    fn into_table(self) -> GroupTable {
        GroupTable {
            symbols: self.symbols as usize,
            log_stay: self.log_stay,
            log_move: self.log_move,
            log_emit: transpose_emissions(
                &dequantise(&self.emissions),
                self.symbols as usize,
                true,
            ),
        }
    }
}

/// `[unit][state]` log P(move on) from log P(stay) of a left-right HMM: the two probabilities
/// of a state sum to 1, and the last state has no next one (`-inf`). Training builds its tables
/// with this too, so a model reads back exactly as it was trained. `libm` keeps it the same
/// natively and in wasm.
pub fn log_move_from_stay(log_stay: &[f32]) -> Vec<f32> {
    log_stay
        .iter()
        .enumerate()
        .map(|(i, &stay)| {
            if i % HMM_STATES == HMM_STATES - 1 {
                f32::NEG_INFINITY
            } else {
                // ln(1 - e^stay), accurate for P(stay) near 0 and near 1.
                libm::log(-libm::expm1(f64::from(stay).min(0.0))) as f32
            }
        })
        .collect()
}

/// The serialised form of a [`Model`]; versions 1-4 read it with their own front end, priors
/// and group tables (`F`, `P`, `G`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredModel<F = FrontEndConfig, P = StreamPriors, G = StoredGroup> {
    frontend: F,
    codebooks: Vec<Codebook>,
    states: Vec<FaceShape>,
    sequences: Vec<[FaceShape; SEQUENCE_LEN]>,
    silence_shape: FaceShape,
    layout: FaceLayout,
    must_end_in_last: bool,
    groups: Vec<G>,
    provenance: Provenance,
    /// Added in version 2.
    refiners: Refiners,
    /// Added in version 3.
    priors: Option<P>,
    /// Added in version 3.
    provisional: Option<ProvisionalFaces>,
}

/// The front end as versions 1-3 store it: without variance normalisation.
#[derive(Deserialize)]
struct FrontEndV3 {
    frame_ms: f32,
    window_ms: f32,
    pre_emphasis: f32,
    mel_bands: usize,
    mel_low_hz: f32,
    mel_high_hz: f32,
    lifter: f32,
    power_floor: f32,
    delta_window: usize,
    causal_deltas: bool,
    mean_scope: MeanScope,
    silence: SilenceConfig,
    remove_dc: bool,
}

impl From<FrontEndV3> for FrontEndConfig {
    fn from(v: FrontEndV3) -> Self {
        FrontEndConfig {
            frame_ms: v.frame_ms,
            window_ms: v.window_ms,
            pre_emphasis: v.pre_emphasis,
            mel_bands: v.mel_bands,
            mel_low_hz: v.mel_low_hz,
            mel_high_hz: v.mel_high_hz,
            lifter: v.lifter,
            power_floor: v.power_floor,
            delta_window: v.delta_window,
            causal_deltas: v.causal_deltas,
            mean_scope: v.mean_scope,
            normalise_variance: false,
            silence: v.silence,
            remove_dc: v.remove_dc,
        }
    }
}

/// Stream priors as version 3 stores them: without variances (unused by its front end).
#[derive(Deserialize)]
struct PriorsV3 {
    means: [f32; RAW_DIMS],
    energy_above_threshold: f32,
    weight_frames: f32,
}

impl From<PriorsV3> for StreamPriors {
    fn from(v: PriorsV3) -> Self {
        StreamPriors {
            means: v.means,
            energy_above_threshold: v.energy_above_threshold,
            weight_frames: v.weight_frames,
            variances: [1.0; RAW_DIMS],
        }
    }
}

impl<G> From<StoredModel<FrontEndV3, PriorsV3, G>>
    for StoredModel<FrontEndConfig, StreamPriors, G>
{
    fn from(v: StoredModel<FrontEndV3, PriorsV3, G>) -> Self {
        StoredModel {
            frontend: v.frontend.into(),
            codebooks: v.codebooks,
            states: v.states,
            sequences: v.sequences,
            silence_shape: v.silence_shape,
            layout: v.layout,
            must_end_in_last: v.must_end_in_last,
            groups: v.groups,
            provenance: v.provenance,
            refiners: v.refiners,
            priors: v.priors.map(Into::into),
            provisional: v.provisional,
        }
    }
}

fn quantise(values: &[f32]) -> StoredEmissions {
    let lowest = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::min);
    if lowest >= 0.0 {
        return StoredEmissions::Levels {
            lowest: 0.0,
            levels: vec![0; values.len()],
        };
    }
    let levels = values
        .iter()
        .map(|&v| {
            let v = if v.is_finite() { v } else { lowest };
            (v / lowest * 255.0).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    StoredEmissions::Levels { lowest, levels }
}

/// Log self-transitions as 16-bit levels: one level is at most 1/65534 of the lowest finite
/// value (about 2e-4 nats on GRID, whose lowest is about -11).
fn quantise_stay(values: &[f32]) -> StoredStay {
    let lowest = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::min);
    let levels = values
        .iter()
        .map(|&v| {
            if v == f32::NEG_INFINITY {
                STAY_NEVER
            } else if lowest < 0.0 && v.is_finite() {
                (v / lowest * 65534.0).round().clamp(0.0, 65534.0) as u16
            } else {
                0
            }
        })
        .collect();
    StoredStay::Levels { lowest, levels }
}

fn dequantise_stay(stored: &StoredStay) -> Vec<f32> {
    match stored {
        StoredStay::Exact(v) => v.clone(),
        StoredStay::Levels { lowest, levels } => levels
            .iter()
            .map(|&q| match q {
                STAY_NEVER => f32::NEG_INFINITY,
                q => q as f32 / 65534.0 * lowest,
            })
            .collect(),
    }
}

fn dequantise(stored: &StoredEmissions) -> Vec<f32> {
    match stored {
        StoredEmissions::Exact(v) => v.clone(),
        StoredEmissions::Levels { lowest, levels } => {
            levels.iter().map(|&q| q as f32 / 255.0 * lowest).collect()
        }
    }
}

/// Serialises a model. With `quantise_emissions`, emission tables are stored as 8-bit levels
/// and log self-transitions as 16-bit levels.
pub fn to_bytes(model: &Model, quantise_emissions: bool) -> Result<Vec<u8>, ModelError> {
    model.validate()?;
    let stored = StoredModel {
        frontend: model.frontend.clone(),
        codebooks: model.codebooks.clone(),
        states: model.states.clone(),
        sequences: model.sequences.clone(),
        silence_shape: model.silence_shape,
        layout: model.layout.clone(),
        must_end_in_last: model.units.must_end_in_last,
        groups: model
            .units
            .groups
            .iter()
            .map(|g| StoredGroup {
                symbols: g.symbols as u16,
                log_stay: if quantise_emissions {
                    quantise_stay(&g.log_stay)
                } else {
                    StoredStay::Exact(g.log_stay.clone())
                },
                emissions: {
                    let state_major = transpose_emissions(&g.log_emit, g.symbols, false);
                    if quantise_emissions {
                        quantise(&state_major)
                    } else {
                        StoredEmissions::Exact(state_major)
                    }
                },
            })
            .collect(),
        provenance: model.provenance.clone(),
        refiners: model.refiners.clone(),
        priors: model.priors.clone(),
        provisional: model.provisional.clone(),
    };
    let payload = postcard::to_allocvec(&stored).map_err(|e| ModelError::Decode(e.to_string()))?;
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len() + CRC_LEN);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&payload);
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    Ok(out)
}

/// Parses and validates a model file.
pub fn from_bytes(bytes: &[u8]) -> Result<Model, ModelError> {
    if bytes.len() < MAGIC.len() || bytes[..4] != MAGIC {
        return Err(ModelError::NotAModel);
    }
    if bytes.len() < HEADER_LEN {
        return Err(ModelError::Truncated {
            expected: HEADER_LEN,
            actual: bytes.len(),
        });
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version > FORMAT_VERSION {
        return Err(ModelError::NewerVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let len = u32::from_le_bytes([bytes[6], bytes[7], bytes[8], bytes[9]]) as usize;
    let expected = HEADER_LEN.saturating_add(len).saturating_add(CRC_LEN);
    if bytes.len() < expected {
        return Err(ModelError::Truncated {
            expected,
            actual: bytes.len(),
        });
    }
    let payload = &bytes[HEADER_LEN..HEADER_LEN + len];
    let crc_at = HEADER_LEN + len;
    let stored_crc = u32::from_le_bytes([
        bytes[crc_at],
        bytes[crc_at + 1],
        bytes[crc_at + 2],
        bytes[crc_at + 3],
    ]);
    let crc = crc32fast::hash(payload);
    if crc != stored_crc {
        return Err(ModelError::Corrupted {
            expected: stored_crc,
            found: crc,
        });
    }
    // Up to version 3 each version's payload is the next one's without its last fields, and
    // postcard writes an absent `Option` as one zero byte: version 1 lacks the refiners (two
    // `None`s), version 2 the priors and the provisional faces (two more). Version 4 added a
    // field to the front end and one to the priors; version 5 no longer stores log P(move on).
    let missing = match version {
        0 | 1 => 4,
        2 => 2,
        _ => 0,
    };
    let decode_error = |e: postcard::Error| ModelError::Decode(e.to_string());
    let model = match version {
        5.. => into_model(postcard::from_bytes::<StoredModel>(payload).map_err(decode_error)?),
        4 => into_model(
            postcard::from_bytes::<StoredModel<FrontEndConfig, StreamPriors, StoredGroupV4>>(
                payload,
            )
            .map_err(decode_error)?,
        ),
        _ => {
            let mut upgraded = payload.to_vec();
            upgraded.resize(payload.len() + missing, 0);
            into_model(
                postcard::from_bytes::<StoredModel<FrontEndV3, PriorsV3, StoredGroupV4>>(&upgraded)
                    .map_err(decode_error)?
                    .into(),
            )
        }
    };
    model.validate()?;
    Ok(model)
}

fn into_model<G: IntoTable>(stored: StoredModel<FrontEndConfig, StreamPriors, G>) -> Model {
    Model {
        frontend: stored.frontend,
        codebooks: stored.codebooks,
        states: stored.states,
        sequences: stored.sequences,
        silence_shape: stored.silence_shape,
        layout: stored.layout,
        units: UnitTables {
            groups: stored.groups.into_iter().map(G::into_table).collect(),
            must_end_in_last: stored.must_end_in_last,
        },
        provenance: stored.provenance,
        refiners: stored.refiners,
        priors: stored.priors,
        provisional: stored.provisional,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_model() -> Model {
        from_bytes(include_bytes!("../../models/default.lsm")).expect("the default model loads")
    }

    fn file(version: u16, payload: &[u8]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&version.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        out.extend_from_slice(payload);
        out.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        out
    }

    /// `model` as version 4 wrote it: log P(move on) stored, emissions as 8-bit levels.
    fn version_4_payload(model: &Model) -> Vec<u8> {
        let stored = StoredModel {
            frontend: model.frontend.clone(),
            codebooks: model.codebooks.clone(),
            states: model.states.clone(),
            sequences: model.sequences.clone(),
            silence_shape: model.silence_shape,
            layout: model.layout.clone(),
            must_end_in_last: model.units.must_end_in_last,
            groups: model
                .units
                .groups
                .iter()
                .map(|g| StoredGroupV4 {
                    symbols: g.symbols as u16,
                    log_stay: g.log_stay.clone(),
                    log_move: g.log_move.clone(),
                    emissions: quantise(&transpose_emissions(&g.log_emit, g.symbols, false)),
                })
                .collect(),
            provenance: model.provenance.clone(),
            refiners: model.refiners.clone(),
            priors: model.priors.clone(),
            provisional: model.provisional.clone(),
        };
        postcard::to_allocvec(&stored).expect("encodes")
    }

    #[test]
    fn log_move_is_the_complement_of_log_stay() {
        let stay = [0.9f64, 0.5, 1e-6, 1.0, 0.0, 0.999_999, 0.25, 0.7];
        let log_stay: Vec<f32> = stay
            .iter()
            .map(|&p| {
                if p > 0.0 {
                    p.ln() as f32
                } else {
                    f32::NEG_INFINITY
                }
            })
            .collect();
        let log_move = log_move_from_stay(&log_stay);
        for (i, (&p, &m)) in stay.iter().zip(&log_move).enumerate() {
            if i % HMM_STATES == HMM_STATES - 1 {
                assert_eq!(m, f32::NEG_INFINITY, "the last state has no next");
            } else {
                let want = (1.0 - p).ln();
                assert!(
                    (f64::from(m) - want).abs() < 1e-5 * want.abs().max(1.0),
                    "{p}: {m}"
                );
            }
        }
        assert_eq!(log_move[4], 0.0, "a state that never stays always moves on");
    }

    #[test]
    fn version_5_round_trips_within_a_level_and_is_smaller() {
        let model = default_model();
        let v4 = file(4, &version_4_payload(&model));
        let v5 = to_bytes(&model, true).expect("writes");
        assert_eq!(u16::from_le_bytes([v5[4], v5[5]]), FORMAT_VERSION);
        // 16-bit log self-transitions and no log P(move on): 155 kB less on GRID.
        assert!(
            v5.len() + 150_000 < v4.len(),
            "{} vs {}",
            v5.len(),
            v4.len()
        );
        let back = from_bytes(&v5).expect("reads back");
        for (a, b) in back.units.groups.iter().zip(&model.units.groups) {
            assert_eq!(a.log_emit, b.log_emit);
            let lowest = b.log_stay.iter().copied().filter(|v| v.is_finite());
            let step = -lowest.fold(0.0f32, f32::min) / 65534.0;
            for (x, y) in a.log_stay.iter().zip(&b.log_stay) {
                assert!(x == y || (x - y).abs() <= step * 0.5 + 1e-6, "{x} vs {y}");
            }
            assert_eq!(a.log_move, log_move_from_stay(&a.log_stay));
        }
        // Exact tables keep log P(stay) as it was.
        let exact = from_bytes(&to_bytes(&model, false).expect("serialises")).expect("parses");
        for (a, b) in exact.units.groups.iter().zip(&model.units.groups) {
            assert_eq!(a.log_stay, b.log_stay);
        }
    }

    #[test]
    fn version_1_to_4_files_still_load() {
        let mut model = default_model();
        // Version 4 stored log P(move on) as it was: read back unchanged.
        assert_eq!(
            from_bytes(&file(4, &version_4_payload(&model))).expect("version 4 parses"),
            model
        );
        // Each older payload is the next one's without its last fields: version 3 also lacks
        // the front end's variance switch (one byte, found as the only one that changes when
        // it is switched on) and the priors' variances (priors left out here), version 2 the
        // priors and the provisional faces (two `None`s, two zero bytes at the end), version 1
        // the refiners as well (two more).
        model.priors = None;
        model.provisional = None;
        model.refiners = Refiners::default();
        let v4 = version_4_payload(&model);
        let mut switched = model.clone();
        switched.frontend.normalise_variance = true;
        let on = version_4_payload(&switched);
        let differing: Vec<usize> = (0..v4.len()).filter(|&i| v4[i] != on[i]).collect();
        assert_eq!(differing.len(), 1, "one byte holds the switch");
        assert_eq!(&v4[v4.len() - 4..], &[0, 0, 0, 0]);
        let mut v3 = v4.clone();
        v3.remove(differing[0]);
        for (version, missing) in [(1u16, 4), (2, 2), (3, 0)] {
            let old = file(version, &v3[..v3.len() - missing]);
            assert_eq!(
                from_bytes(&old).expect("an older version parses"),
                model,
                "version {version}"
            );
        }
    }
}
