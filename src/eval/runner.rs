//! `lipsync eval`: every synthesis mode and every baseline on the same held-out clips.

use super::baselines::{EnergyBaseline, NearestBaseline, RidgeBaseline};
use super::metrics::{score_clip, ClipScore, ModeSummary};
use crate::corpus::Clip;
use crate::decoding::{
    run_realtime, synthesize, DecodeSettings, RealtimeOptions, SearchKind, Source, SynthError,
};
use crate::face::FaceShape;
use crate::features::{self, FeatureError, Normalisation};
use crate::model::Model;
use crate::smoothing::SmoothingSettings;
use crate::training::{prepare_clip, PreparedClip, TrainError, TrainSettings};
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

/// A synthesis mode or baseline scored by `evaluate`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum EvalMode {
    /// Offline, the paper's bounded level building.
    PaperOffline,
    /// Offline, exact search.
    ExactOffline,
    /// Real time (R = 1, one level, previous-face smoothing).
    Realtime,
    /// Baseline: energy -> shape.
    Energy,
    /// Baseline: frame-wise nearest neighbour.
    Nearest,
    /// Baseline: ridge regression with +-6 frames.
    Ridge,
    /// Diagnostic: the same ridge regression on the frame alone (no context).
    RidgeNoContext,
}

impl EvalMode {
    /// Every mode, in report order.
    pub const ALL: [EvalMode; 7] = [
        EvalMode::PaperOffline,
        EvalMode::ExactOffline,
        EvalMode::Realtime,
        EvalMode::Energy,
        EvalMode::Nearest,
        EvalMode::Ridge,
        EvalMode::RidgeNoContext,
    ];

    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            EvalMode::PaperOffline => "paper-offline",
            EvalMode::ExactOffline => "exact-offline",
            EvalMode::Realtime => "real-time",
            EvalMode::Energy => "baseline-energy",
            EvalMode::Nearest => "baseline-nearest",
            EvalMode::Ridge => "baseline-ridge",
            EvalMode::RidgeNoContext => "ridge-no-context",
        }
    }
}

/// Evaluation settings.
#[derive(Clone, Debug)]
pub struct EvalSettings {
    /// Smoothing for the offline modes.
    pub smoothing: SmoothingSettings,
    /// Smoothing for the real-time mode.
    pub realtime_smoothing: SmoothingSettings,
    /// Real-time normalisation; `None` calibrates on the previous test clip of the same speaker
    /// (the paper's few seconds of the user's voice, never the clip being scored).
    pub realtime_normalisation: Option<Normalisation>,
    /// Voiced frames needed per face frame.
    pub voiced_min: usize,
    /// Offline modes: silent gaps of at most this many faces inside speech decode as voice.
    pub bridge_faces: usize,
    /// Offline modes: the voicing threshold moved by this many dB.
    pub threshold_offset_db: f32,
    /// Ridge penalty.
    pub ridge_lambda: f64,
    /// Training frames indexed by the nearest-neighbour baseline.
    pub nearest_frames: usize,
    /// Skip the baselines.
    pub skip_baselines: bool,
    /// Soft output temperature for every mode (`None` = the paper's hard decision).
    pub soft_temperature: Option<f32>,
    /// Real time with [`RealtimeOptions::low_latency`] instead of the paper's decoder.
    pub realtime_low_latency: bool,
    /// Real time: silent faces after voice still decoded as voice.
    pub realtime_hangover_faces: usize,
    /// Correct the faces with the model's refiners, when it has them.
    pub refine: bool,
    /// Score the paper's bounded offline search as well as the exact one.
    pub paper_offline: bool,
}

impl Default for EvalSettings {
    fn default() -> Self {
        Self {
            smoothing: SmoothingSettings::default(),
            realtime_smoothing: SmoothingSettings::default(),
            realtime_normalisation: None,
            voiced_min: 2,
            bridge_faces: 0,
            threshold_offset_db: 0.0,
            ridge_lambda: 100.0,
            nearest_frames: 30_000,
            skip_baselines: false,
            soft_temperature: None,
            realtime_low_latency: false,
            realtime_hangover_faces: 0,
            refine: false,
            paper_offline: true,
        }
    }
}

/// Why evaluation failed.
#[derive(Debug, Error)]
pub enum EvalError {
    /// Preparing a clip failed.
    #[error(transparent)]
    Prepare(#[from] TrainError),
    /// Synthesis failed on a clip.
    #[error("clip {clip}: {source}")]
    Synth {
        /// Clip id.
        clip: String,
        /// Cause.
        source: SynthError,
    },
    /// The real-time front end refused a clip (or the clip calibrating it).
    #[error("clip {clip}: real-time front end: {source}")]
    Realtime {
        /// Clip id.
        clip: String,
        /// Cause.
        source: FeatureError,
    },
    /// Nothing to evaluate.
    #[error("no test clips")]
    NoClips,
}

/// Scores per mode, per clip and overall.
#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    /// Overall means per mode.
    pub summary: Vec<ModeSummary>,
    /// Per-clip scores per mode.
    pub clips: Vec<(String, Vec<ClipScore>)>,
}

/// Scores `model` on `test` clips in every mode, and baselines fitted on `train` clips.
pub fn evaluate(
    model: &Model,
    train: &[Clip],
    test: &[Clip],
    settings: &EvalSettings,
) -> Result<EvalReport, EvalError> {
    if test.is_empty() {
        return Err(EvalError::NoClips);
    }
    let prep_settings = TrainSettings {
        frontend: model.frontend.clone(),
        voiced_min: settings.voiced_min,
        ..TrainSettings::default()
    };
    let truth: Vec<PreparedClip> = test
        .par_iter()
        .map(|c| prepare_clip(c, &prep_settings))
        .collect::<Result<_, _>>()?;
    let mut per_mode: Vec<(EvalMode, Vec<ClipScore>)> = Vec::new();
    let score = |i: usize, shapes: &[FaceShape], sources: Option<&[Source]>| {
        score_clip(
            &test[i].info.id,
            shapes,
            sources,
            &truth[i].faces,
            &truth[i]
                .voiced_faces
                .iter()
                .zip(&truth[i].silent_faces)
                .map(|(a, b)| *a || *b)
                .collect::<Vec<_>>(),
        )
    };
    let offline_modes: &[EvalMode] = if settings.paper_offline {
        &[EvalMode::PaperOffline, EvalMode::ExactOffline]
    } else {
        &[EvalMode::ExactOffline]
    };
    for &mode in offline_modes {
        let decode = DecodeSettings {
            search: if mode == EvalMode::PaperOffline {
                SearchKind::Paper
            } else {
                SearchKind::Exact
            },
            voiced_min: settings.voiced_min,
            bridge_faces: settings.bridge_faces,
            threshold_offset_db: settings.threshold_offset_db,
            soft_temperature: settings.soft_temperature,
            refine: settings.refine,
            ..DecodeSettings::default()
        };
        let scores: Vec<ClipScore> = (0..test.len())
            .into_par_iter()
            .map(|i| {
                let c = &test[i];
                let track = synthesize(
                    model,
                    &c.audio.samples,
                    c.audio.sample_rate,
                    &decode,
                    &settings.smoothing,
                )
                .map_err(|source| EvalError::Synth {
                    clip: c.info.id.clone(),
                    source,
                })?;
                let shapes: Vec<FaceShape> = track.frames.iter().map(|f| f.shape).collect();
                let sources: Vec<Source> = track.frames.iter().map(|f| f.source).collect();
                Ok(score(i, &shapes, Some(&sources)))
            })
            .collect::<Result<_, EvalError>>()?;
        per_mode.push((mode, scores));
    }
    let rt_scores: Vec<ClipScore> = (0..test.len())
        .into_par_iter()
        .map(|i| {
            let c = &test[i];
            let norm = match &settings.realtime_normalisation {
                Some(n) => n.clone(),
                None => calibration_from(test, i, &model.frontend)?,
            };
            let options = RealtimeOptions {
                smoothing: settings.realtime_smoothing.clone(),
                voiced_min: settings.voiced_min,
                soft_temperature: settings.soft_temperature,
                hangover_faces: settings.realtime_hangover_faces,
                refine: settings.refine,
                ..RealtimeOptions::default()
            };
            let options = if settings.realtime_low_latency {
                options.low_latency()
            } else {
                options
            };
            let frames = run_realtime(model, &c.audio.samples, c.audio.sample_rate, norm, options)
                .map_err(|source| EvalError::Realtime {
                    clip: c.info.id.clone(),
                    source,
                })?;
            let shapes: Vec<FaceShape> = frames.iter().map(|f| f.shape).collect();
            let sources: Vec<Source> = frames.iter().map(|f| f.source).collect();
            Ok(score(i, &shapes, Some(&sources)))
        })
        .collect::<Result<_, EvalError>>()?;
    per_mode.push((EvalMode::Realtime, rt_scores));
    if !settings.skip_baselines && !train.is_empty() {
        let train_prep: Vec<PreparedClip> = train
            .par_iter()
            .map(|c| prepare_clip(c, &prep_settings))
            .collect::<Result<_, _>>()?;
        let energy = EnergyBaseline::fit(&train_prep);
        let nearest = NearestBaseline::fit(&train_prep, settings.nearest_frames);
        let ridge = RidgeBaseline::fit(
            &train_prep,
            settings.ridge_lambda,
            super::baselines::RIDGE_CONTEXT,
        );
        let ridge_frame = RidgeBaseline::fit(&train_prep, settings.ridge_lambda, 0);
        let run = |f: &(dyn Fn(&PreparedClip) -> Vec<FaceShape> + Sync)| -> Vec<ClipScore> {
            (0..test.len())
                .into_par_iter()
                .map(|i| score(i, &f(&truth[i]), None))
                .collect()
        };
        per_mode.push((EvalMode::Energy, run(&|p| energy.predict(p))));
        per_mode.push((EvalMode::Nearest, run(&|p| nearest.predict(p))));
        per_mode.push((EvalMode::Ridge, run(&|p| ridge.predict(p))));
        per_mode.push((EvalMode::RidgeNoContext, run(&|p| ridge_frame.predict(p))));
    }
    Ok(EvalReport {
        summary: per_mode
            .iter()
            .map(|(m, s)| ModeSummary::of(m.name(), s))
            .collect(),
        clips: per_mode
            .into_iter()
            .map(|(m, s)| (m.name().to_string(), s))
            .collect(),
    })
}

/// Fixed normalisation measured on the previous test clip of the same speaker (wrapping around),
/// as a user's calibration before speaking would be.
fn calibration_from(
    test: &[Clip],
    i: usize,
    cfg: &features::FrontEndConfig,
) -> Result<Normalisation, EvalError> {
    let speaker = &test[i].info.speaker;
    let n = test.len();
    let other = (1..n)
        .map(|k| (i + n - k) % n)
        .find(|&k| &test[k].info.speaker == speaker)
        .unwrap_or(i);
    let c = &test[other];
    let a = features::analyse(&c.audio.samples, c.audio.sample_rate, cfg).map_err(|source| {
        EvalError::Realtime {
            clip: c.info.id.clone(),
            source,
        }
    })?;
    Ok(Normalisation::Fixed {
        means: a.means,
        threshold: a.threshold,
    })
}
