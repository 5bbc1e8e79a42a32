//! Face states: clusters of voiced face shapes and their HMMs.

use super::{PreparedClip, Progress, TrainError, TrainSettings};
use crate::decoding::FRAMES_PER_FACE;
use crate::face::{FaceShape, SHAPE_DIMS};
use crate::hmm::{self, DiscreteHmm, TrainReport};
use crate::quantise::{kmeans, Codebook, KMeansSettings};
use rayon::prelude::*;

/// The clustered face states.
#[derive(Clone, Debug)]
pub struct FaceStates {
    /// Centroid shape of each state.
    pub shapes: Vec<FaceShape>,
    /// State label of every voiced face frame, per clip (`None` for other frames).
    pub labels: Vec<Vec<Option<u16>>>,
}

/// Clusters the voiced face shapes into `settings.face_states` states.
pub fn cluster(prepared: &[PreparedClip], settings: &TrainSettings) -> FaceStates {
    let mut data = Vec::new();
    for p in prepared {
        for (f, &v) in p.faces.iter().zip(&p.voiced_faces) {
            if v {
                data.extend_from_slice(&f.xy);
            }
        }
    }
    let result = kmeans(
        &data,
        SHAPE_DIMS,
        &KMeansSettings {
            k: settings.face_states,
            max_iterations: settings.kmeans_iterations,
            tolerance: 1e-6,
            seed: settings.seed.wrapping_add(100),
        },
    );
    let shapes: Vec<FaceShape> = result
        .centroids
        .chunks_exact(SHAPE_DIMS)
        .map(|c| {
            let mut s = FaceShape::default();
            s.xy.copy_from_slice(c);
            s
        })
        .collect();
    let mut next = result.labels.iter();
    let labels = prepared
        .iter()
        .map(|p| {
            p.voiced_faces
                .iter()
                .map(|&v| {
                    if v {
                        next.next().map(|&l| l as u16)
                    } else {
                        None
                    }
                })
                .collect()
        })
        .collect();
    FaceStates { shapes, labels }
}

/// Trains the five HMMs of every face state on the 4-symbol sequences of its frames.
///
/// Returns the models as `[state][group]` and one report per HMM.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn train_hmms(
    prepared: &[PreparedClip],
    symbols: &[Vec<[u8; 5]>],
    states: &FaceStates,
    codebooks: &[Codebook],
    background: &[Vec<f64>],
    settings: &TrainSettings,
    progress: &dyn Progress,
) -> Result<(Vec<Vec<DiscreteHmm>>, Vec<TrainReport>), TrainError> {
    progress.stage("state HMMs", states.shapes.len() as u64);
    let per_state: Vec<Result<(Vec<DiscreteHmm>, Vec<TrainReport>), TrainError>> =
        (0..states.shapes.len())
            .into_par_iter()
            .map(|n| {
                let mut models = Vec::with_capacity(codebooks.len());
                let mut reports = Vec::new();
                for (g, cb) in codebooks.iter().enumerate() {
                    let seqs: Vec<Vec<u8>> = prepared
                        .iter()
                        .zip(symbols)
                        .zip(&states.labels)
                        .flat_map(|((p, sym), labels)| {
                            (0..p.faces.len())
                                .filter(move |&j| labels[j] == Some(n as u16))
                                .map(move |j| {
                                    sym[j * FRAMES_PER_FACE..(j + 1) * FRAMES_PER_FACE]
                                        .iter()
                                        .map(|o| o[g])
                                        .collect()
                                })
                        })
                        .collect();
                    let refs: Vec<&[u8]> = seqs.iter().map(|s| s.as_slice()).collect();
                    if refs.is_empty() {
                        // An empty cluster can only arise from duplicate shapes; it emits the background.
                        let mut m = DiscreteHmm::uniform(cb.len(), 0.5, settings.must_end_in_last);
                        m.emit = background[g]
                            .iter()
                            .cycle()
                            .take(m.emit.len())
                            .copied()
                            .collect();
                        m.normalise_emissions(settings.hmm.emission_floor);
                        models.push(m);
                        continue;
                    }
                    let mut m = DiscreteHmm::from_uniform_segmentation(
                        &refs,
                        cb.len(),
                        &background[g],
                        settings.init_prior,
                        settings.must_end_in_last,
                    )?;
                    reports.push(hmm::train(&mut m, &refs, &background[g], &settings.hmm)?);
                    models.push(m);
                }
                progress.advance(1);
                Ok((models, reports))
            })
            .collect();
    progress.finish_stage();
    let mut models = Vec::new();
    let mut reports = Vec::new();
    for r in per_state {
        let (m, rep) = r?;
        models.push(m);
        reports.extend(rep);
    }
    Ok((models, reports))
}
