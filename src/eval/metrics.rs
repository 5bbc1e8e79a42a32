//! Per-clip metrics: Pearson r of lip height and width, landmark RMSE, sources used.

use crate::decoding::Source;
use crate::face::{FaceShape, SHAPE_POINTS};
use serde::Serialize;

/// Pearson correlation of the first `min(a.len(), b.len())` values of two series. Undefined,
/// and NaN, when either series is constant (a flat track) or has fewer than two values: such a
/// clip says nothing about correlation, and scoring it 0 would bias a mean.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return f64::NAN;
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
        f64::NAN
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
    /// Pearson r of lip height; NaN when either track is flat (see [`pearson`]).
    pub lip_height_r: f64,
    /// Pearson r of lip width; NaN when either track is flat.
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
    /// Mean per-clip lip-height r over the clips where it is defined.
    pub lip_height_r: f64,
    /// Mean per-clip lip-width r over the clips where it is defined.
    pub lip_width_r: f64,
    /// Clips whose lip-height or lip-width r is undefined (a flat track), left out of those means.
    pub undefined_r: [usize; 2],
    /// Mean per-clip landmark RMSE.
    pub rmse: f64,
    /// Mean fractions of frames from silence, sequences, states.
    pub sources: [f64; 3],
}

/// Mean of the finite values and how many were not finite; NaN when none is finite.
fn mean_of_defined(values: impl Iterator<Item = f64>) -> (f64, usize) {
    let (mut sum, mut defined, mut undefined) = (0.0, 0usize, 0usize);
    for v in values {
        if v.is_finite() {
            sum += v;
            defined += 1;
        } else {
            undefined += 1;
        }
    }
    let mean = if defined == 0 {
        f64::NAN
    } else {
        sum / defined as f64
    };
    (mean, undefined)
}

impl ModeSummary {
    /// Averages the scores of `mode`.
    pub fn of(mode: &str, scores: &[ClipScore]) -> Self {
        let n = scores.len().max(1) as f64;
        let (lip_height_r, undefined_height) =
            mean_of_defined(scores.iter().map(|c| c.lip_height_r));
        let (lip_width_r, undefined_width) = mean_of_defined(scores.iter().map(|c| c.lip_width_r));
        let mut s = Self {
            mode: mode.to_string(),
            clips: scores.len(),
            lip_height_r,
            lip_width_r,
            undefined_r: [undefined_height, undefined_width],
            ..Default::default()
        };
        for c in scores {
            s.rmse += c.rmse / n;
            for k in 0..3 {
                s.sources[k] += c.sources[k] / n;
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::{slot_of, FaceShape};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn pearson_of_known_series() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!(close(pearson(&x, &[2.0, 4.0, 6.0, 8.0, 10.0]), 1.0));
        assert!(close(pearson(&x, &[5.0, 4.0, 3.0, 2.0, 1.0]), -1.0));
        // Hand-computed: x - mean = -2..2, y - mean = (-1.8, 0.2, -0.8, 1.2, 1.2):
        // sum xy = 7, sum xx = 10, sum yy = 6.8, r = 7 / sqrt(68).
        let y = [1.0, 3.0, 2.0, 4.0, 4.0];
        assert!(close(pearson(&x, &y), 7.0 / 68f64.sqrt()));
        // Invariant under affine maps of either series, and symmetric.
        let y2: Vec<f64> = y.iter().map(|v| 3.0 - 0.5 * v).collect();
        assert!(close(pearson(&x, &y2), -7.0 / 68f64.sqrt()));
        assert!(close(pearson(&y, &x), pearson(&x, &y)));
        // Only the common length counts.
        assert!(close(pearson(&x, &[2.0, 4.0, 6.0]), 1.0));
    }

    #[test]
    fn pearson_of_a_flat_or_short_track_is_undefined_not_zero() {
        assert!(pearson(&[1.0, 2.0, 3.0], &[0.5, 0.5, 0.5]).is_nan());
        assert!(pearson(&[0.2; 4], &[1.0, 2.0, 3.0, 4.0]).is_nan());
        assert!(pearson(&[1.0], &[2.0]).is_nan());
        assert!(pearson(&[], &[]).is_nan());
    }

    /// A shape whose lip height is `h` (point 66 below point 62) and whose every coordinate is
    /// moved by `offset`.
    fn shape(h: f32, offset: f32) -> FaceShape {
        let mut s = FaceShape {
            xy: [offset; crate::face::SHAPE_DIMS],
        };
        s.xy[2 * slot_of(66).expect("the test's input is valid") + 1] += h;
        assert!((s.lip_height() - h).abs() < 1e-7);
        s
    }

    #[test]
    fn score_clip_gives_rmse_per_point_and_skips_untracked_frames() {
        let truth: Vec<FaceShape> = (0..6).map(|j| shape(0.01 * j as f32, 0.0)).collect();
        // Every coordinate 0.03 off: the per-point distance is sqrt(2) * 0.03.
        let predicted: Vec<FaceShape> = (0..6).map(|j| shape(0.01 * j as f32, 0.03)).collect();
        let found = [true, true, false, true, true, true];
        let score = score_clip("c", &predicted, None, &truth, &found);
        assert_eq!(score.frames, 5);
        assert!(
            (score.rmse - 0.03 * 2f64.sqrt()).abs() < 1e-6,
            "{}",
            score.rmse
        );
        assert!(
            (score.lip_height_r - 1.0).abs() < 1e-6,
            "{}",
            score.lip_height_r
        );
        // A flat prediction is undefined, not r = 0.
        let flat: Vec<FaceShape> = (0..6).map(|_| shape(0.02, 0.0)).collect();
        assert!(score_clip("c", &flat, None, &truth, &found)
            .lip_height_r
            .is_nan());
    }

    #[test]
    fn the_mode_summary_leaves_undefined_clips_out_of_the_mean_and_counts_them() {
        let clip = |r: f64, rmse: f64| ClipScore {
            clip: "c".into(),
            frames: 10,
            lip_height_r: r,
            lip_width_r: 0.5,
            rmse,
            sources: [0.5, 0.5, 0.0],
        };
        let s = ModeSummary::of(
            "m",
            &[clip(0.9, 0.01), clip(f64::NAN, 0.02), clip(0.7, 0.03)],
        );
        assert_eq!(s.clips, 3);
        assert!(close(s.lip_height_r, 0.8));
        assert_eq!(s.undefined_r, [1, 0]);
        assert!(close(s.lip_width_r, 0.5));
        assert!(close(s.rmse, 0.02));
        assert!(ModeSummary::of("m", &[clip(f64::NAN, 0.0)])
            .lip_height_r
            .is_nan());
    }
}
