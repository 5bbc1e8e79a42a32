//! `lipsync eval`: every synthesis mode and every baseline on the same held-out clips.

use super::baselines::{EnergyBaseline, NearestBaseline, RidgeBaseline};
use super::metrics::{score_clip, ClipScore, ModeSummary};
use crate::corpus::Clip;
use crate::decoding::{
    run_realtime, search_warp, synthesize_warped, DecodeSettings, FaceKind, LiveFace,
    RealtimeOptions, RealtimeSynth, SearchKind, Source, SynthError, WarpMode, WarpSearch,
};
use crate::face::FaceFrame;
use crate::face::FaceShape;
use crate::features::{self, FeatureError, LiveWarpSettings, Normalisation};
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
    /// Real time (R = 1, one level, previous-face smoothing), warm: normalised as calibrated
    /// on another clip of the speaker (or as `EvalSettings::realtime_normalisation` says).
    Realtime,
    /// Real time on each clip played alone from a cold start, as a user gets it: adaptive
    /// means from the model's stream priors, nothing heard before the clip.
    RealtimeCold,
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
    pub const ALL: [EvalMode; 8] = [
        EvalMode::PaperOffline,
        EvalMode::ExactOffline,
        EvalMode::Realtime,
        EvalMode::RealtimeCold,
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
            EvalMode::RealtimeCold => "real-time-cold",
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
    /// Score the real-time rows only (no offline modes, no baselines).
    pub realtime_only: bool,
    /// Score the paper's bounded offline search as well as the exact one.
    pub paper_offline: bool,
    /// Beyond the paper: vocal-tract-length normalisation, the warp searched over each clip
    /// (`decoding::warp_search`) and used by the offline modes and the warm real-time row
    /// (file mode). `None` = no warp, the paper.
    pub vtln: Option<WarpSearch>,
    /// Beyond the paper: the cold real-time row runs the live warp estimate
    /// ([`LiveWarpSettings::recommended`]) instead of no warp.
    pub vtln_live: bool,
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
            realtime_only: false,
            paper_offline: true,
            vtln: None,
            vtln_live: false,
        }
    }
}

impl EvalSettings {
    /// The offline decoder's settings for `search`.
    pub(crate) fn offline_decode(&self, search: SearchKind) -> DecodeSettings {
        DecodeSettings {
            search,
            voiced_min: self.voiced_min,
            bridge_faces: self.bridge_faces,
            threshold_offset_db: self.threshold_offset_db,
            soft_temperature: self.soft_temperature,
            refine: self.refine,
            ..DecodeSettings::default()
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
    /// How soon the cold real-time stream shows voice.
    pub cold_start: ColdStart,
    /// With [`EvalSettings::vtln`]: the warp chosen for each clip, in clip order.
    pub warps: Vec<f32>,
    /// With [`EvalSettings::vtln`]: seconds spent searching the warps and decoding the clips
    /// once with the exact search (summed over the clips, wall time).
    pub warp_search_seconds: f64,
    /// Seconds spent decoding the clips with the exact search (summed over the clips).
    pub exact_decode_seconds: f64,
}

/// The real-time decoder on each clip alone from a cold start: from the end of the first
/// voiced acoustic frame (the clip's own offline analysis) to the end of the audio heard by
/// the first voiced 40 ms decision.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ColdStart {
    /// Median over the clips that got a voiced face, in ms.
    pub median_ms: f64,
    /// 90th percentile, in ms.
    pub p90_ms: f64,
    /// Largest, in ms.
    pub max_ms: f64,
    /// Clips with voice whose cold stream showed none.
    pub never_voiced: usize,
}

impl ColdStart {
    fn of(lags: &[Option<f64>]) -> Self {
        let mut v: Vec<f64> = lags.iter().flatten().copied().collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| {
            v.get(((v.len() as f64 - 1.0) * q).round().max(0.0) as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        Self {
            median_ms: at(0.5),
            p90_ms: at(0.9),
            max_ms: at(1.0),
            never_voiced: lags.iter().filter(|l| l.is_none()).count(),
        }
    }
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
    let search_decode = settings.offline_decode(SearchKind::Exact);
    let searched: Vec<(f32, f64)> = match &settings.vtln {
        None => vec![(1.0, 0.0); test.len()],
        Some(search) => (0..test.len())
            .into_par_iter()
            .map(|i| {
                let c = &test[i];
                let started = std::time::Instant::now();
                let (choice, _) = search_warp(
                    model,
                    &c.audio.samples,
                    c.audio.sample_rate,
                    search,
                    &search_decode,
                )
                .map_err(|source| EvalError::Synth {
                    clip: c.info.id.clone(),
                    source,
                })?;
                Ok((choice.warp, started.elapsed().as_secs_f64()))
            })
            .collect::<Result<_, EvalError>>()?,
    };
    let warps: Vec<f32> = searched.iter().map(|w| w.0).collect();
    let warp_search_seconds: f64 = searched.iter().map(|w| w.1).sum();
    let mut exact_decode_seconds = 0.0;
    let offline_modes: &[EvalMode] = if settings.realtime_only {
        &[]
    } else if settings.paper_offline {
        &[EvalMode::PaperOffline, EvalMode::ExactOffline]
    } else {
        &[EvalMode::ExactOffline]
    };
    for &mode in offline_modes {
        let decode = settings.offline_decode(if mode == EvalMode::PaperOffline {
            SearchKind::Paper
        } else {
            SearchKind::Exact
        });
        let timed: Vec<(ClipScore, f64)> = (0..test.len())
            .into_par_iter()
            .map(|i| {
                let c = &test[i];
                let started = std::time::Instant::now();
                let (track, _) = synthesize_warped(
                    model,
                    &c.audio.samples,
                    c.audio.sample_rate,
                    WarpMode::Fixed(warps[i]),
                    &decode,
                    &settings.smoothing,
                )
                .map_err(|source| EvalError::Synth {
                    clip: c.info.id.clone(),
                    source,
                })?;
                let seconds = started.elapsed().as_secs_f64();
                let shapes: Vec<FaceShape> = track.frames.iter().map(|f| f.shape).collect();
                let sources: Vec<Source> = track.frames.iter().map(|f| f.source).collect();
                Ok((score(i, &shapes, Some(&sources)), seconds))
            })
            .collect::<Result<_, EvalError>>()?;
        if mode == EvalMode::ExactOffline {
            exact_decode_seconds = timed.iter().map(|t| t.1).sum();
        }
        per_mode.push((mode, timed.into_iter().map(|t| t.0).collect()));
    }
    let warm: Vec<ClipScore> = (0..test.len())
        .into_par_iter()
        .map(|i| {
            let c = &test[i];
            let norm = match &settings.realtime_normalisation {
                Some(n) => n.clone(),
                None => calibration_from(test, i, &model.frontend, warps[i])?,
            };
            let frames = run_realtime(
                model,
                &c.audio.samples,
                c.audio.sample_rate,
                norm,
                RealtimeOptions {
                    warp: warps[i],
                    ..realtime_options(settings)
                },
            )
            .map_err(|source| EvalError::Realtime {
                clip: c.info.id.clone(),
                source,
            })?;
            let shapes: Vec<FaceShape> = frames.iter().map(|f| f.shape).collect();
            let sources: Vec<Source> = frames.iter().map(|f| f.source).collect();
            Ok(score(i, &shapes, Some(&sources)))
        })
        .collect::<Result<_, EvalError>>()?;
    per_mode.push((EvalMode::Realtime, warm));
    let cold: Vec<(ClipScore, Option<f64>)> = (0..test.len())
        .into_par_iter()
        .map(|i| {
            let options = RealtimeOptions {
                live_warp: settings.vtln_live.then(LiveWarpSettings::recommended),
                ..realtime_options(settings)
            };
            let (frames, lag) = cold_start(model, &test[i], options)?;
            let shapes: Vec<FaceShape> = frames.iter().map(|f| f.shape).collect();
            let sources: Vec<Source> = frames.iter().map(|f| f.source).collect();
            Ok((score(i, &shapes, Some(&sources)), lag))
        })
        .collect::<Result<_, EvalError>>()?;
    let (cold_scores, lags): (Vec<ClipScore>, Vec<Option<f64>>) = cold.into_iter().unzip();
    per_mode.push((EvalMode::RealtimeCold, cold_scores));
    if !settings.skip_baselines && !settings.realtime_only && !train.is_empty() {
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
        cold_start: ColdStart::of(&lags),
        warps: if settings.vtln.is_some() {
            warps
        } else {
            Vec::new()
        },
        warp_search_seconds,
        exact_decode_seconds,
    })
}

/// Clip `clip` played alone into a fresh real-time synthesiser (adaptive means from the
/// model's priors), as `run_realtime` does: its decisions, and the lag of the first voiced one
/// after the clip's first voiced frame (`None` when the stream never voiced; `Some(0)` for a
/// clip without voice).
fn cold_start(
    model: &Model,
    clip: &Clip,
    options: RealtimeOptions,
) -> Result<(Vec<FaceFrame>, Option<f64>), EvalError> {
    let (samples, rate) = (&clip.audio.samples, clip.audio.sample_rate);
    let refused = |source| EvalError::Realtime {
        clip: clip.info.id.clone(),
        source,
    };
    let faces =
        (samples.len() as u64 * crate::face::FACE_FPS as u64).div_ceil(rate.max(1) as u64) as usize;
    let mut synth = RealtimeSynth::new(
        model.clone(),
        rate,
        crate::decoding::realtime::adaptive(),
        RealtimeOptions {
            fine_grid: false,
            ..options
        },
    )
    .map_err(refused)?;
    let mut live: Vec<LiveFace> = Vec::with_capacity(faces + 4);
    let mut push = |synth: &mut RealtimeSynth, block: &[f32]| {
        synth.push_live(block, &mut |f: &LiveFace| {
            if f.kind == FaceKind::Decision {
                live.push(*f);
            }
        });
        live.len()
    };
    for block in samples.chunks(128) {
        push(&mut synth, block);
    }
    // Trailing silence flushes the front end's lookahead, as in `run_realtime`.
    let flush = [0.0f32; 128];
    for _ in 0..64 {
        if push(&mut synth, &flush) >= faces {
            break;
        }
    }
    live.truncate(faces);
    let analysis = features::analyse(samples, rate, &model.frontend).map_err(refused)?;
    let lag = match analysis.voiced.iter().position(|&v| v) {
        None => Some(0.0),
        Some(k) => {
            let voice_ms = (k + 1) as f64 * f64::from(model.frontend.frame_ms);
            live.iter()
                .find(|f| f.face.source != Source::Silence)
                .map(|f| f.audio_end_ms - voice_ms)
        }
    };
    Ok((live.into_iter().map(|f| f.face).collect(), lag))
}

/// The real-time decoder's options for `settings` (warm and cold rows alike).
fn realtime_options(settings: &EvalSettings) -> RealtimeOptions {
    let options = RealtimeOptions {
        smoothing: settings.realtime_smoothing.clone(),
        voiced_min: settings.voiced_min,
        soft_temperature: settings.soft_temperature,
        hangover_faces: settings.realtime_hangover_faces,
        refine: settings.refine,
        ..RealtimeOptions::default()
    };
    if settings.realtime_low_latency {
        options.low_latency()
    } else {
        options
    }
}

/// Fixed normalisation measured on the previous test clip of the same speaker (wrapping around),
/// as a user's calibration before speaking would be, under the scored clip's `warp`.
fn calibration_from(
    test: &[Clip],
    i: usize,
    cfg: &features::FrontEndConfig,
    warp: f32,
) -> Result<Normalisation, EvalError> {
    let speaker = &test[i].info.speaker;
    let n = test.len();
    let other = (1..n)
        .map(|k| (i + n - k) % n)
        .find(|&k| &test[k].info.speaker == speaker)
        .unwrap_or(i);
    let c = &test[other];
    let a = features::analyse_warped(&c.audio.samples, c.audio.sample_rate, cfg, warp).map_err(
        |source| EvalError::Realtime {
            clip: c.info.id.clone(),
            source,
        },
    )?;
    Ok(Normalisation::fixed_from(&a))
}
