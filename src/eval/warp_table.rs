//! The vocal-tract-length normalisation's tuning table: for every clip and every candidate warp,
//! both fit criteria and the exact offline lip-height r the warp gives, so a selection rule (the
//! criterion, the prior towards no warp) can be chosen on a validation split without decoding
//! again (`lipsync eval --vtln-table`).

use super::metrics::score_clip;
use super::runner::{EvalError, EvalSettings};
use crate::corpus::Clip;
use crate::decoding::warp_search::{distortion, likelihood_per_frame};
use crate::decoding::{synthesize_analysis, SearchKind, SynthError, WarpSearch};
use crate::face::FaceShape;
use crate::model::Model;
use crate::training::{prepare_clip, TrainSettings};
use rayon::prelude::*;
use serde::Serialize;

/// One clip under one warp.
#[derive(Clone, Debug, Serialize)]
pub struct WarpRow {
    /// Clip id.
    pub clip: String,
    /// The warp factor.
    pub warp: f32,
    /// [`likelihood_per_frame`] of the clip under the warp.
    pub likelihood: f64,
    /// [`distortion`] of the clip under the warp.
    pub distortion: f64,
    /// Exact offline lip-height r with the warp (NaN for a flat track).
    pub exact_lip_height_r: f64,
}

/// The table of `test` for every warp of `search`, decoded as `evaluate`'s exact offline row.
pub fn warp_table(
    model: &Model,
    test: &[Clip],
    settings: &EvalSettings,
    search: &WarpSearch,
) -> Result<Vec<WarpRow>, EvalError> {
    let prep_settings = TrainSettings {
        frontend: model.frontend.clone(),
        voiced_min: settings.voiced_min,
        ..TrainSettings::default()
    };
    let decode = settings.offline_decode(SearchKind::Exact);
    let rows: Vec<Vec<WarpRow>> = test
        .par_iter()
        .map(|c| {
            let failed = |source: SynthError| EvalError::Synth {
                clip: c.info.id.clone(),
                source,
            };
            let truth = prepare_clip(c, &prep_settings)?;
            let found: Vec<bool> = truth
                .voiced_faces
                .iter()
                .zip(&truth.silent_faces)
                .map(|(a, b)| *a || *b)
                .collect();
            let analyses = crate::features::analyse_warps(
                &c.audio.samples,
                c.audio.sample_rate,
                &model.frontend,
                &search.warps,
            )
            .map_err(|e| failed(e.into()))?;
            analyses
                .iter()
                .zip(&search.warps)
                .map(|(a, &warp)| {
                    let track =
                        synthesize_analysis(model, a, &decode, &settings.smoothing, &mut |_| {})
                            .ok_or(SynthError::TooShort {
                                samples: c.audio.samples.len(),
                                sample_rate: c.audio.sample_rate,
                            })
                            .map_err(failed)?;
                    let shapes: Vec<FaceShape> = track.frames.iter().map(|f| f.shape).collect();
                    let score = score_clip(&c.info.id, &shapes, None, &truth.faces, &found);
                    Ok(WarpRow {
                        clip: c.info.id.clone(),
                        warp,
                        likelihood: likelihood_per_frame(model, a, &decode),
                        distortion: distortion(model, a),
                        exact_lip_height_r: score.lip_height_r,
                    })
                })
                .collect()
        })
        .collect::<Result<_, EvalError>>()?;
    Ok(rows.into_iter().flatten().collect())
}
