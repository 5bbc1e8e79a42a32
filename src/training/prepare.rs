//! Per-clip preparation: features, voicing and face shapes in a common origin.

use super::{TrainError, TrainSettings};
use crate::corpus::Clip;
use crate::decoding::offline::face_voicing;
use crate::decoding::FRAMES_PER_FACE;
use crate::face::FaceShape;
use crate::features::{self, FeatureFrame, RawFrame};

/// A clip ready for training.
#[derive(Clone, Debug)]
pub struct PreparedClip {
    /// Clip id.
    pub id: String,
    /// Normalised 27-D features, padded to 4 per face frame.
    pub features: Vec<FeatureFrame>,
    /// Face shapes moved to the common origin.
    pub faces: Vec<FaceShape>,
    /// Face frames that are voiced and tracked.
    pub voiced_faces: Vec<bool>,
    /// Face frames that are silent and tracked.
    pub silent_faces: Vec<bool>,
    /// Where the nose tip sits relative to the common origin, when the clip has one.
    pub nose: Option<(f32, f32)>,
    /// The means the offline analysis subtracted (`[log_energy, c1..c12]`).
    pub means: RawFrame,
    /// The clip's silence threshold on log energy.
    pub threshold: f32,
    /// The clip's standard deviations about `means` (for the stream priors' variances).
    pub spread: RawFrame,
    /// Whether any acoustic frame is above the threshold.
    pub any_voiced: bool,
}

impl PreparedClip {
    /// Acoustic frame indices of all voiced face frames.
    pub fn voiced_acoustic_frames(&self) -> impl Iterator<Item = usize> + '_ {
        self.voiced_faces
            .iter()
            .enumerate()
            .filter(|(_, &v)| v)
            .flat_map(|(j, _)| j * FRAMES_PER_FACE..(j + 1) * FRAMES_PER_FACE)
    }

    /// Face shapes of the voiced, tracked face frames, in order.
    pub fn voiced_shapes(&self) -> impl Iterator<Item = &FaceShape> + '_ {
        shapes_where(&self.faces, &self.voiced_faces)
    }

    /// Face shapes of the silent, tracked face frames, in order.
    pub fn silent_shapes(&self) -> impl Iterator<Item = &FaceShape> + '_ {
        shapes_where(&self.faces, &self.silent_faces)
    }
}

fn shapes_where<'a>(
    faces: &'a [FaceShape],
    flags: &'a [bool],
) -> impl Iterator<Item = &'a FaceShape> + 'a {
    faces
        .iter()
        .zip(flags)
        .filter(|(_, &on)| on)
        .map(|(f, _)| f)
}

fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

fn mouth_centroid(s: &FaceShape) -> (f32, f32) {
    let pts = &s.xy[..40];
    let (mut x, mut y) = (0.0, 0.0);
    for p in pts.chunks_exact(2) {
        x += p[0];
        y += p[1];
    }
    (x / 20.0, y / 20.0)
}

/// Features, voicing and anchored faces of one clip.
///
/// The origin of a clip is the median nose tip over its tracked frames when the corpus has one,
/// else the median mouth centroid: one translation per clip, so head position differences between
/// clips vanish while the mouth still moves against a fixed point within a clip.
pub fn prepare_clip(clip: &Clip, settings: &TrainSettings) -> Result<PreparedClip, TrainError> {
    let analysis = features::analyse(
        &clip.audio.samples,
        clip.audio.sample_rate,
        &settings.frontend,
    )
    .map_err(|source| TrainError::Clip {
        clip: clip.info.id.clone(),
        source,
    })?;
    let acoustic_faces = analysis.features.len().div_ceil(FRAMES_PER_FACE);
    let faces_n = clip.faces.len().min(acoustic_faces);
    let (means, threshold, spread) = (analysis.means, analysis.threshold, analysis.spread);
    let any_voiced = analysis.voiced.iter().any(|&v| v);
    let mut feats = analysis.features;
    let mut voiced = analysis.voiced;
    if let Some(&last) = feats.last() {
        feats.resize(faces_n.max(acoustic_faces) * FRAMES_PER_FACE, last);
    }
    voiced.resize(feats.len(), false);
    let found = |j: usize| clip.found.get(j).copied().unwrap_or(true) && clip.faces[j].is_finite();
    let anchor_source: Vec<(f32, f32)> = match &clip.nose_tip {
        Some(nose) => (0..faces_n)
            .filter(|&j| found(j))
            .filter_map(|j| nose.get(j).copied())
            .collect(),
        None => (0..faces_n)
            .filter(|&j| found(j))
            .map(|j| mouth_centroid(&clip.faces[j]))
            .collect(),
    };
    let ax = median(anchor_source.iter().map(|p| p.0).collect()).unwrap_or(0.0);
    let ay = median(anchor_source.iter().map(|p| p.1).collect()).unwrap_or(0.0);
    let faces: Vec<FaceShape> = clip.faces[..faces_n]
        .iter()
        .map(|f| {
            let mut f = *f;
            f.translate(-ax, -ay);
            f
        })
        .collect();
    let voicing = face_voicing(&voiced, faces_n, settings.voiced_min);
    let voiced_faces: Vec<bool> = (0..faces_n).map(|j| voicing[j] && found(j)).collect();
    let silent_faces: Vec<bool> = (0..faces_n).map(|j| !voicing[j] && found(j)).collect();
    let nose = clip.nose_tip.as_ref().map(|_| (0.0, 0.0));
    feats.truncate(faces_n * FRAMES_PER_FACE);
    Ok(PreparedClip {
        id: clip.info.id.clone(),
        features: feats,
        faces,
        voiced_faces,
        silent_faces,
        nose,
        means,
        threshold,
        spread,
        any_voiced,
    })
}

/// The closed-mouth shape for silent frames and the lip height below which a mouth is closed.
///
/// The shape is the mean of the silent frames whose lips are closest (lowest quarter of lip
/// height); speakers who rest with a slightly open mouth keep that rest shape. A mouth counts as
/// closed at or below the 10th percentile of voiced lip heights (bilabial closures).
pub fn silence_shape<'a, I>(prepared: I) -> (FaceShape, f32)
where
    I: IntoIterator<Item = &'a PreparedClip> + Clone,
{
    let mut silent: Vec<&FaceShape> = prepared
        .clone()
        .into_iter()
        .flat_map(PreparedClip::silent_shapes)
        .collect();
    let mut voiced_heights: Vec<f32> = prepared
        .clone()
        .into_iter()
        .flat_map(PreparedClip::voiced_shapes)
        .map(FaceShape::lip_height)
        .collect();
    voiced_heights.sort_by(f32::total_cmp);
    let closed = voiced_heights
        .get(voiced_heights.len() / 10)
        .copied()
        .unwrap_or(0.0);
    if silent.is_empty() {
        silent = prepared
            .into_iter()
            .flat_map(PreparedClip::voiced_shapes)
            .collect();
    }
    silent.sort_by(|a, b| a.lip_height().total_cmp(&b.lip_height()));
    let keep = silent.len().div_ceil(4).max(1).min(silent.len());
    let mut mean = FaceShape::default();
    for s in &silent[..keep] {
        for (m, v) in mean.xy.iter_mut().zip(s.xy.iter()) {
            *m += v;
        }
    }
    let n = keep.max(1) as f32;
    mean.xy.iter_mut().for_each(|m| *m /= n);
    (mean, closed)
}

/// Moves a prepared clip's faces into the common face of a corpus mix. The clip's nose is
/// dropped: the model's face (and its nose) is the reference corpus's.
pub fn map_faces(clip: &mut PreparedClip, map: &super::face_map::FaceMap) {
    if map.is_identity() {
        return;
    }
    for f in &mut clip.faces {
        *f = map.apply(f);
    }
    clip.nose = None;
}

/// The nose position in model coordinates, when the corpus tracks one.
pub fn mean_nose(prepared: &[PreparedClip]) -> Option<(f32, f32)> {
    prepared.iter().find_map(|p| p.nose)
}
