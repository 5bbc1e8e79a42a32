//! Vocal-tract-length normalisation at decode time: which frequency warp of the front end
//! ([`crate::features::analyse_warps`]) makes a recording fit the model best.
//!
//! Two criteria are offered. [`WarpCriterion::Likelihood`] decodes the recording under each
//! candidate warp with the exact search and keeps the warp whose best path scores highest (the
//! HMMs' own log-likelihood of the quantised frames, per voiced frame): the principled choice,
//! and the most expensive (one decode per warp). [`WarpCriterion::Distortion`] keeps the warp
//! whose voiced frames lie nearest to the model's codewords (mean squared distance over the five
//! codebooks): no decode at all. Every warp sees the same voiced frames (the energy does not
//! depend on the warp), so the scores are comparable. A prior favours no warp: a candidate must
//! beat warp 1 by `prior` (in the criterion's units: nats per voiced frame, or a fraction of
//! the unwarped distortion) per step of the grid away from 1, measured on a log scale.

use super::offline::{decode_symbols, face_symbols, synthesize_analysis, voiced_faces};
use super::{DecodeSettings, SearchKind, SynthError, Track, FRAMES_PER_FACE};
use crate::features::{self, Analysis, GROUP_DIMS, GROUP_OFFSETS};
use crate::model::Model;
use crate::quantise::nearest_distance;
use crate::smoothing::SmoothingSettings;
use serde::{Deserialize, Serialize};

/// What decides which warp fits the model best.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WarpCriterion {
    /// The best path's log-likelihood under the exact search, per voiced frame.
    Likelihood,
    /// Minus the mean squared distance of the voiced frames to their nearest codewords, as a
    /// fraction of the unwarped frames' distance.
    Distortion,
}

/// How to search the warp of one recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WarpSearch {
    /// Candidate warps (see [`crate::features::warp_grid`]); 1 should be among them.
    pub warps: Vec<f32>,
    /// The fit criterion.
    pub criterion: WarpCriterion,
    /// Penalty per `ln(1.25) / 5` of `|ln warp|` (one step of the default grid), in the
    /// criterion's units: nats per voiced frame for the likelihood, a fraction of the unwarped
    /// distortion for the distortion.
    pub prior: f64,
}

impl WarpSearch {
    /// The default: 11 warps from 0.8 to 1.25, the distortion criterion, a prior of
    /// [`DEFAULT_WARP_PRIOR`] (chosen on a validation split, `docs/results.md`).
    pub fn recommended() -> Self {
        Self {
            warps: features::default_warp_grid(),
            criterion: WarpCriterion::Distortion,
            prior: DEFAULT_WARP_PRIOR,
        }
    }
}

/// Vocal-tract-length normalisation at decode time, as `lipsync synth --vtln`, `lipsync eval
/// --vtln` and the wasm `Synthesizer.set_vtln` name it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Vtln {
    /// No warp (the paper).
    Off,
    /// The warp searched over the recording with this criterion.
    Search(WarpCriterion),
    /// This warp, not searched.
    Fixed(f32),
}

/// The VTLN that synthesis runs unless told otherwise (the command line and the wasm
/// `Synthesizer` alike, so that both give the same track).
pub const DEFAULT_VTLN: &str = "distortion";

impl Vtln {
    /// `off`, `likelihood`, `distortion`, or a fixed warp factor in the front end's range; the
    /// error says what is accepted.
    pub fn parse(text: &str) -> Result<Vtln, String> {
        match text.trim() {
            "off" => Ok(Vtln::Off),
            "likelihood" => Ok(Vtln::Search(WarpCriterion::Likelihood)),
            "distortion" => Ok(Vtln::Search(WarpCriterion::Distortion)),
            other => {
                let w: f32 = other.parse().map_err(|_| {
                    format!("'{text}' is none of off, likelihood, distortion or a warp factor")
                })?;
                features::check_warp(w).map_err(|e| e.to_string())?;
                Ok(Vtln::Fixed(w))
            }
        }
    }

    /// The search to run (`None` for `off`), with `prior` per grid step.
    pub fn search(self, prior: f64) -> Option<WarpSearch> {
        match self {
            Vtln::Off => None,
            Vtln::Search(criterion) => Some(WarpSearch {
                criterion,
                prior,
                ..WarpSearch::recommended()
            }),
            Vtln::Fixed(w) => Some(WarpSearch {
                warps: vec![w],
                ..WarpSearch::recommended()
            }),
        }
    }
}

/// The default prior towards no warp: 2 % of the unwarped distortion (or 0.02 nats per voiced
/// frame with the likelihood) per step of the default grid.
pub const DEFAULT_WARP_PRIOR: f64 = 0.02;

/// The outcome of a search.
#[derive(Clone, Debug, PartialEq)]
pub struct WarpChoice {
    /// Index of the chosen warp in [`WarpSearch::warps`].
    pub index: usize,
    /// The chosen warp.
    pub warp: f32,
    /// Each candidate's score (higher is better, prior included).
    pub scores: Vec<f64>,
}

/// One step of the default grid on a log scale.
fn grid_step() -> f64 {
    libm::log(1.25) / 5.0
}

/// Scores every candidate warp of `analyses` (one per `search.warps`) and picks the best; ties
/// go to the warp nearest 1.
pub fn choose_warp(
    model: &Model,
    analyses: &[Analysis],
    search: &WarpSearch,
    decode: &DecodeSettings,
) -> WarpChoice {
    // The distortion is measured relative to no warp's (or the first candidate's), so that the
    // prior means the same for every model and feature scale.
    let reference = match search.criterion {
        WarpCriterion::Distortion => {
            let unwarped = search.warps.iter().position(|&w| w == 1.0).unwrap_or(0);
            analyses
                .get(unwarped)
                .map_or(1.0, |a| distortion(model, a))
                .max(f64::MIN_POSITIVE)
        }
        WarpCriterion::Likelihood => 1.0,
    };
    let scores: Vec<f64> = analyses
        .iter()
        .zip(&search.warps)
        .map(|(a, &w)| {
            let fit = match search.criterion {
                WarpCriterion::Likelihood => likelihood_per_frame(model, a, decode),
                WarpCriterion::Distortion => -distortion(model, a) / reference,
            };
            fit - search.prior * libm::fabs(libm::log(f64::from(w))) / grid_step()
        })
        .collect();
    let mut index = 0;
    for (i, &s) in scores.iter().enumerate() {
        let (w, best_w) = (search.warps[i], search.warps[index]);
        let nearer = libm::fabsf(libm::logf(w)) < libm::fabsf(libm::logf(best_w));
        if s > scores[index] || (s == scores[index] && nearer) {
            index = i;
        }
    }
    WarpChoice {
        index,
        warp: search.warps[index],
        scores,
    }
}

/// The exact search's best-path score of the analysis's voiced faces per voiced acoustic frame
/// (0 without voice).
pub fn likelihood_per_frame(model: &Model, analysis: &Analysis, decode: &DecodeSettings) -> f64 {
    let exact = DecodeSettings {
        search: SearchKind::Exact,
        soft_temperature: None,
        refine: false,
        ..decode.clone()
    };
    let symbols = face_symbols(model, analysis);
    let voiced = voiced_faces(analysis, symbols.len() / FRAMES_PER_FACE, &exact);
    let frames = decode_symbols(model, &exact, &symbols, &voiced, &mut |_| {});
    let total: f64 = frames
        .iter()
        .zip(&voiced)
        .filter(|(_, &v)| v)
        .map(|(f, _)| f64::from(f.log_prob))
        .sum();
    let count = voiced.iter().filter(|&&v| v).count() * FRAMES_PER_FACE;
    if count == 0 {
        0.0
    } else {
        total / count as f64
    }
}

/// Mean over the voiced frames of the squared distance to the nearest codeword, summed over the
/// five codebooks (0 without voice).
pub fn distortion(model: &Model, analysis: &Analysis) -> f64 {
    let mut total = 0.0f64;
    let mut count = 0usize;
    for (frame, _) in analysis
        .features
        .iter()
        .zip(&analysis.voiced)
        .filter(|(_, &v)| v)
    {
        for (g, book) in model.codebooks.iter().enumerate() {
            let a = GROUP_OFFSETS[g];
            total += f64::from(nearest_distance(book, &frame[a..a + GROUP_DIMS[g]]));
        }
        count += 1;
    }
    if count == 0 {
        0.0
    } else {
        total / count as f64
    }
}

/// Analyses `samples` under every candidate warp of `search` and returns the choice with the
/// chosen warp's analysis.
pub fn search_warp(
    model: &Model,
    samples: &[f32],
    sample_rate: u32,
    search: &WarpSearch,
    decode: &DecodeSettings,
) -> Result<(WarpChoice, Analysis), SynthError> {
    let mut analyses =
        features::analyse_warps(samples, sample_rate, &model.frontend, &search.warps)?;
    let choice = choose_warp(model, &analyses, search, decode);
    let chosen = analyses.swap_remove(choice.index);
    Ok((choice, chosen))
}

/// [`crate::decoding::synthesize`] with the warp that fits the model best (`search`), or with
/// the fixed `warp` when `search` is `None`. Returns the track and the warp used.
pub fn synthesize_warped(
    model: &Model,
    samples: &[f32],
    sample_rate: u32,
    warp: WarpMode<'_>,
    decode: &DecodeSettings,
    smoothing: &SmoothingSettings,
) -> Result<(Track, f32), SynthError> {
    let (analysis, used) = match warp {
        WarpMode::Search(search) => {
            let (choice, analysis) = search_warp(model, samples, sample_rate, search, decode)?;
            (analysis, choice.warp)
        }
        WarpMode::Fixed(w) => (
            features::analyse_warped(samples, sample_rate, &model.frontend, w)?,
            w,
        ),
    };
    let track = synthesize_analysis(model, &analysis, decode, smoothing, &mut |_| {}).ok_or(
        SynthError::TooShort {
            samples: samples.len(),
            sample_rate,
        },
    )?;
    Ok((track, used))
}

/// Which warp a decode uses.
#[derive(Clone, Copy, Debug)]
pub enum WarpMode<'a> {
    /// Search it over the recording.
    Search(&'a WarpSearch),
    /// This one (1 = no warp).
    Fixed(f32),
}
