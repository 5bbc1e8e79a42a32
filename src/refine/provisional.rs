//! Beyond the paper: provisional faces between the real-time decisions.
//!
//! The real-time decoder decides one face per 40 ms, when its four 10 ms frames are in. In
//! between, the live path shows an estimate after every frame: the last decided face moved by
//! a linear map of what the face being built has said so far (the mean features of its frames
//! heard and the newest frame's own) and of the previous face's features. One map per number of frames heard (1 to 3),
//! each a [`Refiner`] with the context [`ProvisionalFaces::CONTEXT`] whose "decoded face" is the
//! last decision; fitted by ridge regression of the truth of the face being built on the
//! training split (`training::provisional`). The decision, when it comes, replaces the estimate.

use super::{FaceFeatures, RefineContext, Refiner, RefinerError};
use crate::face::{FaceShape, FRAMES_PER_FACE, SHAPE_DIMS};
use serde::{Deserialize, Serialize};

/// The maps of provisional faces, one per number of frames heard of the face being built.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProvisionalFaces {
    /// `maps[k - 1]` estimates the face after `k` of its frames (`k` = 1..FRAMES_PER_FACE).
    pub maps: Vec<Refiner>,
}

impl ProvisionalFaces {
    /// What every map reads: the previous face's mean features, the partial face's and the
    /// newest frame's (`features_past` 2, in that order), and the last decided face (its
    /// projection, `decoded_past` 0).
    pub const CONTEXT: RefineContext = RefineContext {
        features_past: 2,
        features_future: 0,
        decoded_past: 0,
        decoded_future: 0,
    };

    /// Checks there is one map per partial face and that each reads [`Self::CONTEXT`].
    pub fn validate(&self) -> Result<(), RefinerError> {
        if self.maps.len() != FRAMES_PER_FACE - 1 {
            return Err(RefinerError(format!(
                "{} provisional-face maps, expected {}",
                self.maps.len(),
                FRAMES_PER_FACE - 1
            )));
        }
        for m in &self.maps {
            m.validate()?;
            if m.context != Self::CONTEXT {
                return Err(RefinerError(
                    "a provisional-face map reads another context".into(),
                ));
            }
        }
        Ok(())
    }

    /// The estimate after `frames_heard` (1..FRAMES_PER_FACE) frames of the face being built:
    /// `last` (the last decided face) corrected from `previous` (the last face's mean
    /// features), `partial` (the mean features of the frames heard) and `newest` (the newest
    /// frame's features). Allocates nothing.
    pub fn estimate(
        &self,
        frames_heard: usize,
        previous: &FaceFeatures,
        partial: &FaceFeatures,
        newest: &FaceFeatures,
        last: &FaceShape,
    ) -> FaceShape {
        let mut out = *last;
        let Some(map) = frames_heard.checked_sub(1).and_then(|i| self.maps.get(i)) else {
            return out;
        };
        let mut projection = [0.0f32; SHAPE_DIMS];
        let projection = &mut projection[..map.components()];
        map.project(last, projection);
        let projection: &[f32] = projection;
        map.correct(
            |d| Self::context_features(d, previous, partial, newest),
            |_| projection,
            &mut out,
        );
        out
    }

    /// The features the maps read at context offset `d` (see [`Self::CONTEXT`]).
    pub fn context_features<'a>(
        d: isize,
        previous: &'a FaceFeatures,
        partial: &'a FaceFeatures,
        newest: &'a FaceFeatures,
    ) -> &'a FaceFeatures {
        match d {
            ..=-2 => previous,
            -1 => partial,
            _ => newest,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::FEATURE_DIMS;

    fn map(bias_on_first: f32) -> Refiner {
        let k = 2;
        let mut basis = vec![0.0f32; k * SHAPE_DIMS];
        basis[0] = 1.0;
        basis[SHAPE_DIMS + 1] = 1.0;
        let inputs = ProvisionalFaces::CONTEXT.inputs(k);
        let mut weights = vec![0.0f32; k * (inputs + 1)];
        // Component 0 follows the partial face's and the newest frame's energy, component 1
        // has a bias.
        weights[FEATURE_DIMS] = 1.0;
        weights[2 * FEATURE_DIMS] = 0.5;
        weights[2 * (inputs + 1) - 1] = bias_on_first;
        Refiner {
            context: ProvisionalFaces::CONTEXT,
            mean_shape: FaceShape::default(),
            basis,
            weights,
            silence_residual: vec![0.0; k],
        }
    }

    #[test]
    fn estimates_move_the_last_face_by_what_the_partial_face_says() {
        let p = ProvisionalFaces {
            maps: vec![map(0.5), map(1.0), map(2.0)],
        };
        p.validate().expect("valid maps");
        let mut partial = [0.0f32; FEATURE_DIMS];
        partial[0] = 0.25;
        let previous = [9.0f32; FEATURE_DIMS];
        let mut newest = [0.0f32; FEATURE_DIMS];
        newest[0] = 1.0;
        let last = FaceShape::default();
        let e = p.estimate(2, &previous, &partial, &newest, &last);
        assert_eq!(e.xy[0], 0.75);
        assert_eq!(e.xy[1], 1.0);
        // Nothing heard, or a whole face heard: the last face stays.
        assert_eq!(p.estimate(0, &previous, &partial, &newest, &last), last);
        let whole = p.estimate(FRAMES_PER_FACE, &previous, &partial, &newest, &last);
        assert_eq!(whole, last);
        let short = ProvisionalFaces {
            maps: vec![map(0.0)],
        };
        assert!(short.validate().is_err());
    }
}
