//! Face sequences: clusters of voiced five-frame windows and their sub-sequence HMMs.

use super::{PreparedClip, Progress, TrainError, TrainSettings};
use crate::decoding::FRAMES_PER_FACE;
use crate::face::{FaceShape, SHAPE_DIMS};
use crate::features::FEATURE_DIMS;
use crate::hmm::{self, DiscreteHmm};
use crate::model::{subsequence_span, SEQUENCE_LEN, SUBSEQUENCES};
use crate::quantise::{kmeans, Codebook, KMeansSettings};
use rayon::prelude::*;

/// A window of five consecutive voiced face frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// Clip index in the prepared list.
    pub clip: u32,
    /// First face frame.
    pub start: u32,
}

/// A cluster's representative: a real training window.
#[derive(Clone, Debug)]
pub struct Representative {
    /// The window.
    pub window: Window,
    /// Its five face shapes.
    pub faces: [FaceShape; SEQUENCE_LEN],
}

/// The result of sequence clustering.
#[derive(Clone, Debug)]
pub struct Clustered {
    /// One representative per non-empty cluster.
    pub representatives: Vec<Representative>,
}

/// Statistics of sequence HMM training.
#[derive(Clone, Debug, Default)]
pub struct SequenceStats {
    /// Mean windows per sequence.
    pub mean_windows: f64,
    /// Fewest windows of any sequence.
    pub min_windows: usize,
    /// HMMs trained.
    pub reports: usize,
    /// Sum of Baum-Welch iterations.
    pub iterations_sum: f64,
    /// Total log-likelihood before and after training.
    pub log_likelihood: (f64, f64),
}

/// Every window of five voiced, tracked face frames, in clip order.
pub fn collect_windows(prepared: &[PreparedClip]) -> Vec<Window> {
    let mut out = Vec::new();
    for (c, p) in prepared.iter().enumerate() {
        let n = p.voiced_faces.len();
        for j in 0..n.saturating_sub(SEQUENCE_LEN - 1) {
            if p.voiced_faces[j..j + SEQUENCE_LEN].iter().all(|&v| v) {
                out.push(Window {
                    clip: c as u32,
                    start: j as u32,
                });
            }
        }
    }
    out
}

fn window_faces(prepared: &[PreparedClip], w: Window) -> &[FaceShape] {
    let s = w.start as usize;
    &prepared[w.clip as usize].faces[s..s + SEQUENCE_LEN]
}

fn window_acoustics(prepared: &[PreparedClip], w: Window) -> &[[f32; FEATURE_DIMS]] {
    let s = w.start as usize * FRAMES_PER_FACE;
    &prepared[w.clip as usize].features[s..s + SEQUENCE_LEN * FRAMES_PER_FACE]
}

/// Clusters an even subsample of the windows into `settings.sequences` clusters.
///
/// The distance is `face_weight * |dF|^2 / var_F + acoustic_weight * |dA|^2 / var_A`, where F are
/// the five face shapes, A the twenty 27-D acoustic vectors, and var the total variance of each
/// part over the sample, so the weights compare like with like.
pub fn cluster(
    prepared: &[PreparedClip],
    windows: &[Window],
    settings: &TrainSettings,
    progress: &dyn Progress,
) -> Clustered {
    progress.stage("sequence clustering", 1);
    let stride = windows
        .len()
        .div_ceil(settings.cluster_windows.max(1))
        .max(1);
    let sample: Vec<Window> = windows.iter().step_by(stride).copied().collect();
    let face_dims = SEQUENCE_LEN * SHAPE_DIMS;
    let ac_dims = SEQUENCE_LEN * FRAMES_PER_FACE * FEATURE_DIMS;
    let dims = face_dims + ac_dims;
    let mut data = Vec::with_capacity(sample.len() * dims);
    for &w in &sample {
        data.extend(window_faces(prepared, w).iter().flat_map(|f| f.xy));
        data.extend(window_acoustics(prepared, w).iter().flatten());
    }
    let variance = |offset: usize, len: usize| -> f64 {
        let n = sample.len().max(1) as f64;
        let mut mean = vec![0.0f64; len];
        for row in data.chunks_exact(dims) {
            for (m, &v) in mean.iter_mut().zip(&row[offset..offset + len]) {
                *m += v as f64 / n;
            }
        }
        let mut var = 0.0;
        for row in data.chunks_exact(dims) {
            for (m, &v) in mean.iter().zip(&row[offset..offset + len]) {
                var += (v as f64 - m).powi(2) / n;
            }
        }
        var.max(1e-12)
    };
    let face_scale = (settings.face_weight as f64 / variance(0, face_dims)).sqrt() as f32;
    let ac_scale = (settings.acoustic_weight as f64 / variance(face_dims, ac_dims)).sqrt() as f32;
    for row in data.chunks_exact_mut(dims) {
        row[..face_dims].iter_mut().for_each(|v| *v *= face_scale);
        row[face_dims..].iter_mut().for_each(|v| *v *= ac_scale);
    }
    let result = kmeans(
        &data,
        dims,
        &KMeansSettings {
            k: settings.sequences,
            max_iterations: settings.kmeans_iterations,
            tolerance: 1e-5,
            seed: settings.seed.wrapping_add(200),
        },
    );
    let mut best: Vec<Option<(usize, f32)>> = vec![None; settings.sequences];
    for (i, (row, &l)) in data.chunks_exact(dims).zip(&result.labels).enumerate() {
        let c = &result.centroids[l as usize * dims..(l as usize + 1) * dims];
        let d: f32 = row.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum();
        let slot = &mut best[l as usize];
        if slot.is_none_or(|(_, bd)| d < bd) {
            *slot = Some((i, d));
        }
    }
    let representatives = best
        .into_iter()
        .flatten()
        .map(|(i, _)| {
            let window = sample[i];
            let faces: [FaceShape; SEQUENCE_LEN] =
                std::array::from_fn(|k| window_faces(prepared, window)[k]);
            Representative { window, faces }
        })
        .collect();
    progress.advance(1);
    progress.finish_stage();
    Clustered { representatives }
}

/// RMS landmark distance (eye-corner units) between a window's faces and a representative's.
fn face_rms(a: &[FaceShape], b: &[FaceShape; SEQUENCE_LEN]) -> f32 {
    let sq: f32 = a.iter().zip(b.iter()).map(|(x, y)| x.distance_sq(y)).sum();
    (sq / (SEQUENCE_LEN * SHAPE_DIMS) as f32).sqrt()
}

/// Trains the 15 x 5 HMMs of every sequence; returns them as `[sequence][sub-sequence][group]`.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn train_hmms(
    prepared: &[PreparedClip],
    symbols: &[Vec<[u8; 5]>],
    windows: &[Window],
    clustered: &Clustered,
    codebooks: &[Codebook],
    background: &[Vec<f64>],
    settings: &TrainSettings,
    progress: &dyn Progress,
) -> Result<(Vec<Vec<Vec<DiscreteHmm>>>, SequenceStats), TrainError> {
    progress.stage("sequence HMMs", clustered.representatives.len() as u64);
    let obs_of = |w: Window, start: usize, len: usize, g: usize| -> Vec<u8> {
        let a = (w.start as usize + start) * FRAMES_PER_FACE;
        symbols[w.clip as usize][a..a + len * FRAMES_PER_FACE]
            .iter()
            .map(|o| o[g])
            .collect()
    };
    type PerSequence = (Vec<Vec<DiscreteHmm>>, usize, usize, f64, (f64, f64));
    let results: Vec<Result<PerSequence, TrainError>> = clustered
        .representatives
        .par_iter()
        .map(|rep| {
            let mut near: Vec<(f32, usize)> = windows
                .iter()
                .enumerate()
                .map(|(i, &w)| (face_rms(window_faces(prepared, w), &rep.faces), i))
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let within = near
                .iter()
                .take_while(|(d, _)| *d <= settings.similarity_threshold)
                .count();
            let take = within
                .clamp(settings.min_windows, settings.max_windows)
                .min(near.len());
            let chosen: Vec<Window> = near[..take].iter().map(|&(_, i)| windows[i]).collect();
            let mut subs = Vec::with_capacity(SUBSEQUENCES);
            let (mut reports, mut iterations, mut ll) = (0usize, 0.0f64, (0.0f64, 0.0f64));
            for sub in 0..SUBSEQUENCES {
                let (start, len) = subsequence_span(sub);
                let mut groups = Vec::with_capacity(codebooks.len());
                for (g, cb) in codebooks.iter().enumerate() {
                    let own = obs_of(rep.window, start, len, g);
                    let mut m = DiscreteHmm::from_uniform_segmentation(
                        &[own.as_slice()],
                        cb.len(),
                        &background[g],
                        settings.init_prior,
                        settings.must_end_in_last,
                    )?;
                    let data: Vec<Vec<u8>> =
                        chosen.iter().map(|&w| obs_of(w, start, len, g)).collect();
                    let refs: Vec<&[u8]> = data.iter().map(|d| d.as_slice()).collect();
                    let r = hmm::train(&mut m, &refs, &background[g], &settings.hmm)?;
                    reports += 1;
                    iterations += r.iterations as f64;
                    ll.0 += r.initial_log_likelihood;
                    ll.1 += r.final_log_likelihood;
                    groups.push(m);
                }
                subs.push(groups);
            }
            progress.advance(1);
            Ok((subs, chosen.len(), reports, iterations, ll))
        })
        .collect();
    progress.finish_stage();
    let mut models = Vec::with_capacity(results.len());
    let mut stats = SequenceStats {
        min_windows: usize::MAX,
        ..Default::default()
    };
    let mut total_windows = 0usize;
    for r in results {
        let (subs, n, reports, iterations, ll) = r?;
        models.push(subs);
        total_windows += n;
        stats.min_windows = stats.min_windows.min(n);
        stats.reports += reports;
        stats.iterations_sum += iterations;
        stats.log_likelihood.0 += ll.0;
        stats.log_likelihood.1 += ll.1;
    }
    stats.mean_windows = total_windows as f64 / models.len().max(1) as f64;
    if models.is_empty() {
        stats.min_windows = 0;
    }
    Ok((models, stats))
}
