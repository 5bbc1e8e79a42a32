//! Training settings (the paper's values by default) and progress reporting.

use super::TrainError;
use crate::features::FrontEndConfig;
use crate::hmm;
use serde::{Deserialize, Serialize};

/// Every training setting. Defaults follow the paper where it gives a value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainSettings {
    /// Front end (stored in the model; synthesis uses the same).
    pub frontend: FrontEndConfig,
    /// Codebook size per feature group (the paper gives none; measured, see README).
    pub codebook_sizes: [usize; 5],
    /// Most acoustic frames used to fit each codebook (evenly subsampled).
    pub vq_max_samples: usize,
    /// Lloyd iterations for every k-means.
    pub kmeans_iterations: usize,
    /// Number of face states (paper: 16).
    pub face_states: usize,
    /// Number of face sequences (paper: 128).
    pub sequences: usize,
    /// Windows used to cluster sequences, evenly subsampled (paper: ~1500 from 80 s).
    pub cluster_windows: usize,
    /// Weight of the face-shape part of the sequence distance.
    pub face_weight: f32,
    /// Weight of the acoustic part of the sequence distance.
    pub acoustic_weight: f32,
    /// Windows whose RMS landmark distance to a representative is at most this (eye-corner
    /// units) train its sub-sequence HMMs.
    pub similarity_threshold: f32,
    /// At least this many nearest windows train each sequence, whatever the threshold.
    pub min_windows: usize,
    /// At most this many nearest windows train each sequence.
    pub max_windows: usize,
    /// A face frame is voiced when at least this many of its 4 acoustic frames are.
    pub voiced_min: usize,
    /// Baum-Welch settings.
    pub hmm: hmm::TrainSettings,
    /// Pseudo-count when initialising a sub-sequence HMM from its representative's own vectors.
    pub init_prior: f64,
    /// Viterbi paths must end in the last HMM state.
    pub must_end_in_last: bool,
    /// Seed of every random choice.
    pub seed: u64,
    /// Beyond the paper: fit the refiners (`crate::refine`) on the model's own decodings of the
    /// training split; `None` = the paper.
    pub refine: Option<super::RefineSettings>,
    /// Beyond the paper: train on augmented copies of the clips as well (`super::augment`);
    /// `None` = the clips as they are.
    pub augment: Option<super::AugmentSettings>,
    /// With several corpora: how each corpus's movements are scaled onto the first one's
    /// (`super::FaceScale`; one factor per region by default).
    #[serde(skip_serializing_if = "super::FaceScale::is_default")]
    pub face_scale: super::FaceScale,
    /// Written by training, never read from a settings file: with several corpora, how each
    /// corpus's faces were mapped onto the first one's (`super::face_map`), estimated from
    /// the data. Empty for a single corpus.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub face_maps: Vec<super::FaceMap>,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            frontend: FrontEndConfig::default(),
            codebook_sizes: [16; 5],
            vq_max_samples: 60_000,
            kmeans_iterations: 30,
            face_states: 16,
            sequences: 128,
            cluster_windows: 6_000,
            face_weight: 1.0,
            acoustic_weight: 0.5,
            similarity_threshold: 0.03,
            min_windows: 20,
            max_windows: 200,
            voiced_min: 2,
            hmm: hmm::TrainSettings::default(),
            init_prior: 4.0,
            must_end_in_last: true,
            seed: 2002,
            refine: None,
            augment: None,
            face_scale: super::FaceScale::default(),
            face_maps: Vec::new(),
        }
    }
}

impl TrainSettings {
    pub(crate) fn check(&self) -> Result<(), TrainError> {
        let bad = |m: String| Err(TrainError::Settings(m));
        if let Some(k) = self
            .codebook_sizes
            .iter()
            .find(|&&k| !(2..=256).contains(&k))
        {
            return bad(format!("codebook size {k} outside 2..=256"));
        }
        if self.face_states == 0 || self.face_states > u16::MAX as usize {
            return bad(format!("face_states = {}", self.face_states));
        }
        if self.sequences == 0 || self.sequences > u16::MAX as usize {
            return bad(format!("sequences = {}", self.sequences));
        }
        if !(self.face_weight >= 0.0 && self.acoustic_weight >= 0.0)
            || self.face_weight + self.acoustic_weight <= 0.0
        {
            return bad("face_weight and acoustic_weight must be >= 0 and not both 0".into());
        }
        if !(1..=4).contains(&self.voiced_min) {
            return bad(format!("voiced_min = {} outside 1..=4", self.voiced_min));
        }
        if self.min_windows == 0 || self.max_windows < self.min_windows {
            return bad(format!(
                "min_windows = {}, max_windows = {}",
                self.min_windows, self.max_windows
            ));
        }
        if let Some(r) = &self.refine {
            if !r.realtime.is_causal() {
                return bad("the real-time refiner cannot read future faces".into());
            }
            let components = 1..=crate::face::SHAPE_DIMS;
            if !components.contains(&r.components)
                || !components.contains(&r.realtime_components)
                || r.lambda.is_nan()
                || r.lambda < 0.0
            {
                return bad(format!(
                    "refiner components = {} / {}, lambda = {}",
                    r.components, r.realtime_components, r.lambda
                ));
            }
        }
        if let Some(a) = &self.augment {
            a.check().map_err(TrainError::Settings)?;
        }
        if !self.face_maps.is_empty() {
            return bad(
                "face_maps is written by training (the maps are estimated from the corpora); \
                 remove it from the settings"
                    .into(),
            );
        }
        Ok(())
    }
}

/// Progress of a long training run (the CLI draws bars from it).
pub trait Progress: Sync {
    /// A new stage with `total` steps begins.
    fn stage(&self, name: &str, total: u64);
    /// `n` more steps of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage is finished.
    fn finish_stage(&self);
}

/// Progress that reports nothing (tests, library use).
pub struct SilentProgress;

impl Progress for SilentProgress {
    fn stage(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64) {}
    fn finish_stage(&self) {}
}

/// What a training run did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TrainSummary {
    /// Clips used.
    pub clips: usize,
    /// Face frames in those clips.
    pub face_frames: usize,
    /// Voiced face frames.
    pub voiced_frames: usize,
    /// Voiced five-frame windows.
    pub windows: usize,
    /// Sequences kept.
    pub sequences: usize,
    /// Mean number of windows training a sequence's HMMs.
    pub mean_training_windows: f64,
    /// Smallest number of windows training a sequence's HMMs.
    pub min_training_windows: usize,
    /// HMMs trained.
    pub hmm_reports: usize,
    /// Mean Baum-Welch iterations per HMM.
    pub mean_iterations: f64,
    /// Total log-likelihood of the state HMMs' data before and after training.
    pub state_log_likelihood: (f64, f64),
    /// Total log-likelihood of the sequence HMMs' data before and after training.
    pub sequence_log_likelihood: (f64, f64),
    /// Wall-clock seconds.
    pub seconds: f64,
}
