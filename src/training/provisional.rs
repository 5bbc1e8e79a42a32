//! Fitting the provisional-face maps (`crate::refine::ProvisionalFaces`) on the trained model's
//! own live decodings of the training split: for every provisional face the live decoder
//! would show, ridge regression of the truth of the face being built, minus the last decision,
//! along the principal directions of the training shapes.

use super::refiner::{principal_directions, speaker_calibration, RidgeFit};
use super::PreparedClip;
use crate::corpus::Clip;
use crate::decoding::{FaceKind, LiveFace, ProvisionalInputs, RealtimeOptions, RealtimeSynth};
use crate::face::{FRAMES_PER_FACE, SHAPE_DIMS};
use crate::model::Model;
use crate::refine::{ProvisionalFaces, Refiner};
use rayon::prelude::*;

/// Principal components of the provisional faces' correction. 12 keeps the three estimates per
/// 40 ms at about a third of the real-time refiner's multiply-adds.
pub const PROVISIONAL_COMPONENTS: usize = 12;

/// One provisional face of a training clip: what it was estimated from and its face index.
struct Row {
    index: usize,
    inputs: ProvisionalInputs,
}

/// Fits the maps for `model` (trained, with its real-time refiner, without maps yet) on
/// `clips`, the first `originals` of them the originals, any others augmented copies; `None`
/// when the clips give too few rows.
pub fn fit_provisional(
    model: &Model,
    clips: &[Clip],
    prepared: &[PreparedClip],
    originals: usize,
    lambda: f64,
) -> Option<ProvisionalFaces> {
    let (mean_shape, basis) = principal_directions(prepared, PROVISIONAL_COMPONENTS);
    let k = basis.len() / SHAPE_DIMS;
    let mut model = model.clone();
    model.provisional = None;
    let rows: Vec<Vec<Row>> = (0..clips.len())
        .into_par_iter()
        .map(|i| live_rows(&model, clips, i, originals).unwrap_or_default())
        .collect();
    let template = Refiner {
        context: ProvisionalFaces::CONTEXT,
        mean_shape,
        basis: basis.clone(),
        weights: Vec::new(),
        silence_residual: vec![0.0; k],
    };
    let d = template.inputs();
    let mut fits: Vec<RidgeFit> = (1..FRAMES_PER_FACE).map(|_| RidgeFit::new(d, k)).collect();
    let mut input = vec![0.0f32; d];
    let mut projection = vec![0.0f32; k];
    let mut residual = vec![0.0f32; k];
    for (clip_rows, p) in rows.iter().zip(prepared) {
        for row in clip_rows {
            let j = row.index;
            let tracked = j < p.faces.len() && (p.voiced_faces[j] || p.silent_faces[j]);
            let heard = row.inputs.frames_heard;
            if !tracked || !row.inputs.heard_voice || heard == 0 || heard >= FRAMES_PER_FACE {
                continue;
            }
            template.project(&row.inputs.last, &mut projection);
            let i = &row.inputs;
            template.gather_inputs(
                |d| ProvisionalFaces::context_features(d, &i.previous, &i.partial, &i.newest),
                |_| &projection,
                &mut input,
            );
            let mut diff = p.faces[j];
            for (x, y) in diff.xy.iter_mut().zip(row.inputs.last.xy.iter()) {
                *x -= y;
            }
            for (r, b) in residual.iter_mut().zip(basis.chunks_exact(SHAPE_DIMS)) {
                *r = b.iter().zip(diff.xy.iter()).map(|(b, x)| b * x).sum();
            }
            fits[heard - 1].add(&input, &residual);
        }
    }
    let maps = fits
        .into_iter()
        .map(|fit| {
            Some(Refiner {
                weights: fit.solve(lambda)?,
                ..template.clone()
            })
        })
        .collect::<Option<Vec<_>>>()?;
    let faces = ProvisionalFaces { maps };
    faces.validate().ok()?;
    Some(faces)
}

/// The provisional faces of clip `i` as the live path decodes it (calibrated on another clip
/// of the speaker, like the real-time refiner's fit).
fn live_rows(model: &Model, clips: &[Clip], i: usize, originals: usize) -> Option<Vec<Row>> {
    let norm = speaker_calibration(model, clips, i, originals)?;
    let c = &clips[i];
    let mut synth = RealtimeSynth::new(
        model.clone(),
        c.audio.sample_rate,
        norm,
        RealtimeOptions::live(),
    )
    .ok()?;
    let mut rows = Vec::new();
    let mut keep = |face: &LiveFace, inputs: Option<&ProvisionalInputs>| {
        if let (FaceKind::Provisional, Some(inputs)) = (face.kind, inputs) {
            rows.push(Row {
                index: face.face.index as usize,
                inputs: *inputs,
            });
        }
    };
    for block in c.audio.samples.chunks(128) {
        synth.push_live_with_inputs(block, &mut keep);
    }
    Some(rows)
}
