//! Training a model from a corpus (section 3.3 of the paper).
//!
//! 1. [`prepare`]: features, silence and face frames of every clip, faces moved to a common origin.
//! 2. VQ codebooks per feature group (k-means++).
//! 3. [`face_states`]: 16 clusters of voiced face shapes; their HMMs learn from every frame so labelled.
//! 4. [`sequences`]: 128 clusters of voiced five-frame windows (face and acoustic distance); each
//!    keeps a representative window, and its 15 sub-sequence HMMs learn from every window whose
//!    faces are close to the representative's.
//! 5. Beyond the paper, [`refiner`]: the refiners, fitted on the model's own decodings.
//!
//! Training is native only (it uses threads) and deterministic: the same corpus and settings give
//! a bit-identical model whatever the thread count.

#![cfg(not(target_arch = "wasm32"))]

pub mod augment;
pub mod face_map;
pub mod face_states;
pub mod mix;
pub mod prepare;
mod provisional;
mod refiner;
pub mod sequences;
mod settings;
mod tables;

pub use augment::{AugmentSettings, FitClips};
pub use face_map::{FaceMap, FaceScale};
pub use mix::MixPart;
pub use prepare::{prepare_clip, PreparedClip};
pub use refiner::RefineSettings;
pub use settings::{Progress, SilentProgress, TrainSettings, TrainSummary};

use crate::corpus::Clip;
use crate::features::{GROUP_DIMS, GROUP_OFFSETS};
use crate::hmm::HmmError;
use crate::model::{FaceLayout, Model, Provenance};
use crate::quantise::{kmeans, Codebook, KMeansSettings};
use rayon::prelude::*;
use std::time::Instant;
use thiserror::Error;

/// Why training failed.
#[derive(Debug, Error)]
pub enum TrainError {
    /// A clip could not be analysed.
    #[error("clip {clip}: {source}")]
    Clip {
        /// Clip id.
        clip: String,
        /// What went wrong.
        source: crate::features::FeatureError,
    },
    /// Too little usable data for the requested model.
    #[error("not enough training data: {0}")]
    NotEnoughData(String),
    /// Invalid settings.
    #[error("invalid training settings: {0}")]
    Settings(String),
    /// HMM training failed.
    #[error("HMM training failed: {0}")]
    Hmm(#[from] HmmError),
}

/// Trains a model on `clips` (usually the corpus's training split).
pub fn train(
    clips: &[Clip],
    corpus_name: &str,
    settings: &TrainSettings,
    progress: &dyn Progress,
) -> Result<(Model, TrainSummary), TrainError> {
    let part = MixPart {
        name: corpus_name.to_string(),
        weight: 1.0,
        available: clips.len(),
    };
    train_mix(clips, &vec![0; clips.len()], &[part], settings, progress)
}

/// Trains a model on clips from several corpora: `origin[i]` is the index in `parts` of the
/// corpus `clips[i]` came from. With more than one part, every corpus's faces are mapped onto
/// the first one's ([`face_map`]) and the maps are recorded in the model's settings.
pub fn train_mix(
    clips: &[Clip],
    origin: &[usize],
    parts: &[MixPart],
    settings: &TrainSettings,
    progress: &dyn Progress,
) -> Result<(Model, TrainSummary), TrainError> {
    settings.check()?;
    if origin.len() != clips.len() || origin.iter().any(|&o| o >= parts.len()) {
        return Err(TrainError::Settings(format!(
            "{} clips with {} corpus labels for {} corpora",
            clips.len(),
            origin.len(),
            parts.len()
        )));
    }
    if let Some(p) = parts.iter().find(|p| mix::check_weight(p.weight).is_err()) {
        return Err(TrainError::Settings(format!(
            "corpus {}: weight {} (must be above 0)",
            p.name, p.weight
        )));
    }
    let started = Instant::now();
    let mut summary = TrainSummary::default();
    let original_clips = clips.len();
    let augmented;
    let clips = match &settings.augment {
        Some(a) => {
            progress.stage("augmenting", (a.copies * clips.len()) as u64);
            augmented = augment::augmented_clips(clips, a, &|| progress.advance(1));
            progress.finish_stage();
            &augmented[..]
        }
        None => clips,
    };

    progress.stage("features", clips.len() as u64);
    let prepared: Vec<PreparedClip> = clips
        .par_iter()
        .map(|clip| {
            let p = prepare_clip(clip, settings);
            progress.advance(1);
            p
        })
        .collect::<Result<Vec<_>, _>>()?;
    progress.finish_stage();
    let mut prepared = prepared;
    let face_maps = if parts.len() > 1 {
        mix::face_maps(
            &prepared[..original_clips],
            origin,
            parts,
            settings.face_scale,
        )
    } else {
        Vec::new()
    };
    if !face_maps.is_empty() {
        // Augmented copies follow the originals, copy by copy, in the originals' order.
        for (i, p) in prepared.iter_mut().enumerate() {
            prepare::map_faces(p, &face_maps[origin[i % original_clips]]);
        }
    }
    summary.clips = prepared.len();
    summary.voiced_frames = prepared
        .iter()
        .map(|p| p.voiced_faces.iter().filter(|&&v| v).count())
        .sum();
    summary.face_frames = prepared.iter().map(|p| p.faces.len()).sum();
    if summary.voiced_frames < settings.face_states.max(settings.sequences) {
        return Err(TrainError::NotEnoughData(format!(
            "{} voiced face frames in {} clips; at least {} needed",
            summary.voiced_frames,
            summary.clips,
            settings.face_states.max(settings.sequences)
        )));
    }

    // The parts fitted after augmentation may learn from the originals only (the copies
    // follow them in `prepared` and `clips`).
    let fit_count = |pick: fn(&AugmentSettings) -> FitClips| match &settings.augment {
        Some(a) => pick(a).count(original_clips, prepared.len()),
        None => prepared.len(),
    };
    let codebook_clips = fit_count(|a| a.codebooks_from);
    let offline_clips = fit_count(|a| a.offline_refiner_from);
    let live_clips = fit_count(|a| a.live_from);
    let priors_clips = fit_count(|a| a.priors_from);

    progress.stage("codebooks", GROUP_DIMS.len() as u64);
    let codebooks: Vec<Codebook> = (0..GROUP_DIMS.len())
        .map(|g| {
            let cb = train_codebook(&prepared[..codebook_clips], g, settings);
            progress.advance(1);
            cb
        })
        .collect();
    progress.finish_stage();
    let symbols: Vec<Vec<[u8; 5]>> = prepared
        .par_iter()
        .map(|p| {
            p.features
                .iter()
                .map(|f| quantise_frame(&codebooks, f))
                .collect()
        })
        .collect();
    let background = tables::background(&prepared, &symbols, &codebooks);

    let states = face_states::cluster(&prepared, settings);
    let state_hmms = face_states::train_hmms(
        &prepared,
        &symbols,
        &states,
        &codebooks,
        &background,
        settings,
        progress,
    )?;

    let windows = sequences::collect_windows(&prepared);
    summary.windows = windows.len();
    if windows.len() < settings.sequences {
        return Err(TrainError::NotEnoughData(format!(
            "{} voiced five-frame windows; at least {} needed for {} sequences",
            windows.len(),
            settings.sequences,
            settings.sequences
        )));
    }
    let clustered = sequences::cluster(&prepared, &windows, settings, progress);
    let (seq_hmms, seq_stats) = sequences::train_hmms(
        &prepared,
        &symbols,
        &windows,
        &clustered,
        &codebooks,
        &background,
        settings,
        progress,
    )?;
    summary.sequences = clustered.representatives.len();
    summary.mean_training_windows = seq_stats.mean_windows;
    summary.min_training_windows = seq_stats.min_windows;

    let (silence_shape, closed_lip_height) = prepare::silence_shape(&prepared);
    let units = tables::build(&state_hmms.0, &seq_hmms, settings.must_end_in_last);
    summary.hmm_reports = state_hmms.1.len() + seq_stats.reports;
    summary.mean_iterations = (state_hmms
        .1
        .iter()
        .map(|r| r.iterations as f64)
        .sum::<f64>()
        + seq_stats.iterations_sum)
        / summary.hmm_reports.max(1) as f64;
    summary.state_log_likelihood = state_hmms
        .1
        .iter()
        .map(|r| (r.initial_log_likelihood, r.final_log_likelihood))
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    summary.sequence_log_likelihood = seq_stats.log_likelihood;
    let used: Vec<usize> = (0..parts.len())
        .map(|k| origin.iter().filter(|&&o| o == k).count())
        .collect();
    let corpus_name = mix::describe(parts, &used);
    let recorded = TrainSettings {
        face_maps,
        ..settings.clone()
    };
    let mut model = Model {
        frontend: settings.frontend.clone(),
        codebooks,
        states: states.shapes.clone(),
        sequences: clustered.representatives.iter().map(|r| r.faces).collect(),
        silence_shape,
        layout: FaceLayout {
            nose_tip: prepare::mean_nose(&prepared),
            closed_lip_height,
        },
        units,
        provenance: Provenance {
            corpus: match &settings.augment {
                Some(a) => format!(
                    "{corpus_name}, and {} augmented copies of each clip, seed {}",
                    a.copies, a.seed
                ),
                None => corpus_name,
            },
            settings_json: serde_json::to_string(&recorded).unwrap_or_default(),
            voiced_frames: summary.voiced_frames as u64,
            windows: summary.windows as u64,
        },
        refiners: Default::default(),
        priors: None,
        provisional: None,
    };
    model.priors = crate::features::StreamPriors::from_clips(
        prepared[..priors_clips]
            .iter()
            .filter(|p| p.any_voiced)
            .map(|p| (p.means, p.threshold, p.spread)),
    );
    model
        .validate()
        .map_err(|e| TrainError::Settings(e.to_string()))?;
    if let Some(refine) = &settings.refine {
        progress.stage("refiners", 2);
        model.refiners = refiner::fit_refiners(
            &model,
            (&clips[..offline_clips], &prepared[..offline_clips]),
            (&clips[..live_clips], &prepared[..live_clips]),
            original_clips,
            refine,
            progress,
        );
        progress.finish_stage();
        progress.stage("provisional faces", 1);
        model.provisional = provisional::fit_provisional(
            &model,
            &clips[..live_clips],
            &prepared[..live_clips],
            original_clips,
            refine.lambda,
        );
        progress.advance(1);
        progress.finish_stage();
        model
            .validate()
            .map_err(|e| TrainError::Settings(e.to_string()))?;
    }
    summary.seconds = started.elapsed().as_secs_f64();
    Ok((model, summary))
}

fn quantise_frame(codebooks: &[Codebook], f: &crate::features::FeatureFrame) -> [u8; 5] {
    let mut out = [0u8; 5];
    for (g, o) in out.iter_mut().enumerate() {
        let a = GROUP_OFFSETS[g];
        *o = codebooks[g].encode(&f[a..a + GROUP_DIMS[g]]);
    }
    out
}

/// k-means++ codebook of group `g` over the acoustic frames of voiced faces (evenly subsampled).
fn train_codebook(prepared: &[PreparedClip], g: usize, settings: &TrainSettings) -> Codebook {
    let dims = GROUP_DIMS[g];
    let a = GROUP_OFFSETS[g];
    let total: usize = prepared
        .iter()
        .map(|p| p.voiced_acoustic_frames().count())
        .sum();
    let stride = total.div_ceil(settings.vq_max_samples.max(1)).max(1);
    let mut data = Vec::with_capacity((total / stride + 1) * dims);
    let mut i = 0usize;
    for p in prepared {
        for k in p.voiced_acoustic_frames() {
            if i % stride == 0 {
                data.extend_from_slice(&p.features[k][a..a + dims]);
            }
            i += 1;
        }
    }
    let result = kmeans(
        &data,
        dims,
        &KMeansSettings {
            k: settings.codebook_sizes[g],
            max_iterations: settings.kmeans_iterations,
            tolerance: 1e-5,
            seed: settings.seed.wrapping_add(g as u64),
        },
    );
    Codebook {
        dims,
        centroids: result.centroids,
    }
}
