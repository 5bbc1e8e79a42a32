//! A common face for corpora with different faces: each corpus's shapes mapped onto the first
//! corpus's neutral mouth and spread of movement.
//!
//! Corpora differ in their faces as much as in their voices: the articulatory synthesiser's
//! mouths are about 40 % narrower than the GRID speaker's and move by different amounts. Trained
//! together as they are, the model's states mix two mouths, and lip width on the real face
//! breaks. So every corpus after the first (the *reference*, whose face space the model
//! outputs) is mapped, per region (lips 48-67, jaw 5-11) and axis, by
//!
//! `common = reference_neutral + scale * (shape - neutral)`,
//!
//! where `neutral` is the corpus's closed rest mouth ([`super::prepare::silence_shape`] of its
//! clips: the mean of the closest-lipped quarter of its silent frames) and `scale` the ratio of
//! the reference's to the corpus's RMS displacement from its neutral over voiced frames. A rest
//! mouth maps onto the reference's rest mouth, and speech moves it as far as the reference
//! speaker moves his. The map is affine per coordinate, so it leaves every per-clip Pearson r
//! of the corpus's own lip height and width unchanged.

use super::prepare::{silence_shape, PreparedClip};
use crate::face::{FaceShape, SHAPE_POINTS};
use serde::{Deserialize, Serialize};

/// Shape slots of the lips (48-67); the rest (5-11) are the jaw.
const LIP_POINTS: usize = 20;

/// Scales outside this range would blow up a corpus's small movements: clamped.
const SCALE_RANGE: (f32, f32) = (0.25, 4.0);

/// A region that moves less than this along an axis (RMS, eye-corner units) does not move
/// there at all (the articulatory jaw has no sideways motion): its scale stays 1 instead of
/// a ratio of rounding noise.
const MIN_SPREAD: f64 = 1e-4;

/// How [`FaceMap`] scales a corpus's movements.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaceScale {
    /// One scale per region and axis: each axis moves as far as the reference's does.
    Axes,
    /// One scale per region for both axes (the RMS of the two): the corpus's own proportions of
    /// sideways and vertical movement are kept. The default: with the articulatory corpus it
    /// kept GRID's lip width (`docs/training.md`).
    #[default]
    Uniform,
}

impl FaceScale {
    /// True for the default (left out of stored settings, so older settings read the same).
    pub fn is_default(&self) -> bool {
        *self == FaceScale::default()
    }
}

/// How one corpus's faces map onto the common face.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaceMap {
    /// Corpus name (its directory's name).
    pub corpus: String,
    /// Weight the corpus trained with (share of its clips, see `lipsync train --corpus`).
    pub weight: f32,
    /// Training clips of the corpus used (before augmentation).
    pub clips: usize,
    /// The corpus's own rest mouth.
    pub neutral: FaceShape,
    /// The reference corpus's rest mouth, onto which `neutral` maps.
    pub target: FaceShape,
    /// Displacement scales: lips x, lips y, jaw x, jaw y.
    pub scale: [f32; 4],
}

impl FaceMap {
    /// The identity map of the reference corpus onto itself.
    pub fn identity(corpus: &str, weight: f32, clips: usize, neutral: FaceShape) -> Self {
        Self {
            corpus: corpus.to_string(),
            weight,
            clips,
            neutral,
            target: neutral,
            scale: [1.0; 4],
        }
    }

    fn scale_of(&self, slot: usize, axis: usize) -> f32 {
        let region = usize::from(slot >= LIP_POINTS);
        self.scale[2 * region + axis]
    }

    /// The shape in the common face.
    pub fn apply(&self, shape: &FaceShape) -> FaceShape {
        let mut out = *shape;
        for (i, v) in out.xy.iter_mut().enumerate() {
            let s = self.scale_of(i / 2, i % 2);
            *v = self.target.xy[i] + s * (*v - self.neutral.xy[i]);
        }
        out
    }

    /// The common-face shape back in the corpus's own face (the inverse of [`FaceMap::apply`]).
    pub fn invert(&self, shape: &FaceShape) -> FaceShape {
        let mut out = *shape;
        for (i, v) in out.xy.iter_mut().enumerate() {
            let s = self.scale_of(i / 2, i % 2);
            *v = self.neutral.xy[i] + (*v - self.target.xy[i]) / s;
        }
        out
    }

    /// True when the map changes nothing (the reference corpus).
    pub fn is_identity(&self) -> bool {
        self.scale == [1.0; 4] && self.neutral == self.target
    }
}

/// RMS displacement from `neutral` over the voiced frames of `clips`: lips x, lips y, jaw x,
/// jaw y.
fn spread<'a>(clips: impl IntoIterator<Item = &'a PreparedClip>, neutral: &FaceShape) -> [f64; 4] {
    let mut sum = [0.0f64; 4];
    let mut frames = 0usize;
    for shape in clips.into_iter().flat_map(PreparedClip::voiced_shapes) {
        frames += 1;
        for slot in 0..SHAPE_POINTS {
            let region = usize::from(slot >= LIP_POINTS);
            for axis in 0..2 {
                let d = f64::from(shape.xy[2 * slot + axis] - neutral.xy[2 * slot + axis]);
                sum[2 * region + axis] += d * d;
            }
        }
    }
    let per_region = [LIP_POINTS, SHAPE_POINTS - LIP_POINTS];
    std::array::from_fn(|k| (sum[k] / (frames.max(1) * per_region[k / 2]) as f64).sqrt())
}

/// Rest mouth and spread of one corpus's prepared clips.
pub(crate) struct FaceStats {
    neutral: FaceShape,
    spread: [f64; 4],
}

impl FaceStats {
    /// Measures the clips of one corpus.
    pub(crate) fn of<'a, I>(clips: I) -> Self
    where
        I: IntoIterator<Item = &'a PreparedClip> + Clone,
    {
        let (neutral, _) = silence_shape(clips.clone());
        let spread = spread(clips, &neutral);
        Self { neutral, spread }
    }

    /// The map of a corpus with these statistics onto the `reference` corpus.
    pub(crate) fn map_onto(
        &self,
        reference: &FaceStats,
        mode: FaceScale,
        corpus: &str,
        weight: f32,
        clips: usize,
    ) -> FaceMap {
        let spreads = |s: &[f64; 4]| match mode {
            FaceScale::Axes => *s,
            FaceScale::Uniform => {
                let both = |a: f64, b: f64| ((a * a + b * b) / 2.0).sqrt();
                let (lips, jaw) = (both(s[0], s[1]), both(s[2], s[3]));
                [lips, lips, jaw, jaw]
            }
        };
        let (own, theirs) = (spreads(&self.spread), spreads(&reference.spread));
        let scale = std::array::from_fn(|k| {
            if own[k] > MIN_SPREAD && theirs[k] > MIN_SPREAD {
                ((theirs[k] / own[k]) as f32).clamp(SCALE_RANGE.0, SCALE_RANGE.1)
            } else {
                1.0
            }
        });
        FaceMap {
            corpus: corpus.to_string(),
            weight,
            clips,
            neutral: self.neutral,
            target: reference.neutral,
            scale,
        }
    }

    /// The identity map of the reference corpus.
    pub(crate) fn identity(&self, corpus: &str, weight: f32, clips: usize) -> FaceMap {
        FaceMap::identity(corpus, weight, clips, self.neutral)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::SHAPE_DIMS;

    fn shape(seed: usize) -> FaceShape {
        let mut s = FaceShape::default();
        for (i, v) in s.xy.iter_mut().enumerate() {
            *v = ((i * 7 + seed * 13) % 17) as f32 * 0.01 - 0.08;
        }
        s
    }

    fn odd_map() -> FaceMap {
        FaceMap {
            corpus: "b".into(),
            weight: 1.0,
            clips: 1,
            neutral: shape(1),
            target: shape(2),
            scale: [1.6, 0.7, 2.5, 0.3],
        }
    }

    #[test]
    fn neutral_goes_to_target_and_invert_undoes_apply() {
        let m = odd_map();
        let at_rest = m.apply(&m.neutral);
        for i in 0..SHAPE_DIMS {
            assert!((at_rest.xy[i] - m.target.xy[i]).abs() < 1e-6);
        }
        let s = shape(5);
        let back = m.invert(&m.apply(&s));
        for i in 0..SHAPE_DIMS {
            assert!((back.xy[i] - s.xy[i]).abs() < 1e-5, "coordinate {i}");
        }
    }

    #[test]
    fn lip_height_scales_by_the_lip_y_scale() {
        let m = odd_map();
        let s = shape(9);
        let moved = m.apply(&s).lip_height() - m.target.lip_height();
        let own = s.lip_height() - m.neutral.lip_height();
        assert!((moved - 0.7 * own).abs() < 1e-6, "{moved} vs {own}");
        let wide = m.apply(&s).lip_width() - m.target.lip_width();
        let own_w = s.lip_width() - m.neutral.lip_width();
        assert!((wide - 1.6 * own_w).abs() < 1e-6);
    }

    #[test]
    fn scales_match_the_reference_spread_per_axis_or_per_region() {
        let reference = FaceStats {
            neutral: shape(1),
            spread: [0.02, 0.04, 0.01, 0.03],
        };
        let corpus = FaceStats {
            neutral: shape(2),
            spread: [0.005, 0.05, 0.0, 0.06],
        };
        let axes = corpus.map_onto(&reference, FaceScale::Axes, "b", 1.0, 5);
        let want = [4.0, 0.8, 1.0, 0.5];
        for (got, want) in axes.scale.iter().zip(want) {
            assert!((got - want).abs() < 1e-6, "{:?}", axes.scale);
        }
        let uniform = corpus.map_onto(&reference, FaceScale::Uniform, "b", 1.0, 5);
        let lips =
            ((0.02f64.powi(2) + 0.04f64.powi(2)) / (0.005f64.powi(2) + 0.05f64.powi(2))).sqrt();
        let jaw = ((0.01f64.powi(2) + 0.03f64.powi(2)) / 0.06f64.powi(2)).sqrt();
        let want = [lips, lips, jaw, jaw].map(|v| v as f32);
        for (got, want) in uniform.scale.iter().zip(want) {
            assert!((got - want).abs() < 1e-6, "{:?}", uniform.scale);
        }
        assert_eq!((uniform.neutral, uniform.target), (shape(2), shape(1)));
        // A 100-fold smaller movement is clamped, not blown up.
        let still = FaceStats {
            neutral: shape(2),
            spread: [0.0002, 0.04, 0.01, 0.03],
        };
        assert_eq!(
            still
                .map_onto(&reference, FaceScale::Axes, "c", 1.0, 5)
                .scale[0],
            4.0
        );
    }

    #[test]
    fn identity_changes_nothing() {
        let m = FaceMap::identity("a", 1.0, 3, shape(3));
        assert!(m.is_identity());
        let s = shape(4);
        let same = m.apply(&s);
        assert!(same.xy.iter().zip(&s.xy).all(|(a, b)| (a - b).abs() < 1e-6));
        assert!(!odd_map().is_identity());
    }
}
