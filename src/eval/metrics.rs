//! Per-clip metrics: Pearson r of lip height and width, landmark RMSE, sources used.

use crate::decoding::Source;
use crate::face::{FaceShape, SHAPE_POINTS};
use serde::Serialize;

/// Pearson correlation of two series; 0 when either is constant or they are empty.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return 0.0;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (a[i] - ma, b[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    if saa <= 1e-18 || sbb <= 1e-18 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// Scores of one clip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClipScore {
    /// Clip id.
    pub clip: String,
    /// Frames compared (tracked ground-truth frames).
    pub frames: usize,
    /// Pearson r of lip height.
    pub lip_height_r: f64,
    /// Pearson r of lip width.
    pub lip_width_r: f64,
    /// RMS landmark error per point, in eye-corner units.
    pub rmse: f64,
    /// Fractions of frames from silence, sequences and states.
    pub sources: [f64; 3],
}

/// Scores `predicted` against `truth`, over frames where `found` is set.
pub fn score_clip(
    clip: &str,
    predicted: &[FaceShape],
    sources: Option<&[Source]>,
    truth: &[FaceShape],
    found: &[bool],
) -> ClipScore {
    let n = predicted.len().min(truth.len());
    let keep: Vec<usize> = (0..n)
        .filter(|&j| found.get(j).copied().unwrap_or(true))
        .collect();
    let ph: Vec<f64> = keep
        .iter()
        .map(|&j| predicted[j].lip_height() as f64)
        .collect();
    let th: Vec<f64> = keep.iter().map(|&j| truth[j].lip_height() as f64).collect();
    let pw: Vec<f64> = keep
        .iter()
        .map(|&j| predicted[j].lip_width() as f64)
        .collect();
    let tw: Vec<f64> = keep.iter().map(|&j| truth[j].lip_width() as f64).collect();
    let sq: f64 = keep
        .iter()
        .map(|&j| predicted[j].distance_sq(&truth[j]) as f64)
        .sum();
    let rmse = (sq / (keep.len().max(1) * SHAPE_POINTS) as f64).sqrt();
    let mut counts = [0usize; 3];
    if let Some(src) = sources {
        for &j in &keep {
            match src.get(j) {
                Some(Source::Silence) => counts[0] += 1,
                Some(Source::Sequence { .. }) => counts[1] += 1,
                Some(Source::State { .. }) => counts[2] += 1,
                None => {}
            }
        }
    }
    let total = keep.len().max(1) as f64;
    ClipScore {
        clip: clip.to_string(),
        frames: keep.len(),
        lip_height_r: pearson(&ph, &th),
        lip_width_r: pearson(&pw, &tw),
        rmse,
        sources: counts.map(|c| c as f64 / total),
    }
}

/// Averages over the clips of one mode.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ModeSummary {
    /// Mode name.
    pub mode: String,
    /// Clips scored.
    pub clips: usize,
    /// Mean per-clip lip-height r.
    pub lip_height_r: f64,
    /// Mean per-clip lip-width r.
    pub lip_width_r: f64,
    /// Mean per-clip landmark RMSE.
    pub rmse: f64,
    /// Mean fractions of frames from silence, sequences, states.
    pub sources: [f64; 3],
}

impl ModeSummary {
    /// Averages the scores of `mode`.
    pub fn of(mode: &str, scores: &[ClipScore]) -> Self {
        let n = scores.len().max(1) as f64;
        let mut s = Self {
            mode: mode.to_string(),
            clips: scores.len(),
            ..Default::default()
        };
        for c in scores {
            s.lip_height_r += c.lip_height_r / n;
            s.lip_width_r += c.lip_width_r / n;
            s.rmse += c.rmse / n;
            for k in 0..3 {
                s.sources[k] += c.sources[k] / n;
            }
        }
        s
    }
}
