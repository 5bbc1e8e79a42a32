//! Stream priors: what a live stream assumes about its speech before it has heard any.
//!
//! A stream that starts cold has no means to subtract and no idea of the speaker's level. The
//! model carries the training corpus's answer: the mean MFCCs of voiced speech and how far the
//! mean voiced log energy lies above the silence threshold (a level relative to what the stream
//! hears, so the microphone's gain does not matter). The streaming front end subtracts a blend
//! `w * stream + (1 - w) * prior` with `w = n / (n + weight_frames)` after `n` voiced frames, so
//! the first syllable is normalised by the priors and the stream's own means take over as speech
//! arrives.

use serde::{Deserialize, Serialize};

use super::error::FeatureError;
use super::{RawFrame, RAW_DIMS};

/// Voiced frames after which the stream's own means weigh as much as the priors (0.5 s of
/// speech). Chosen on the training split: see `docs/training.md`.
pub const DEFAULT_PRIOR_WEIGHT_FRAMES: f32 = 50.0;

/// Priors of a live stream (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamPriors {
    /// Means of voiced frames, `[_, c1..c12]`: the clips' own means averaged over the corpus.
    /// Element 0 is unused (the energy prior is [`energy_above_threshold`](Self::energy_above_threshold)).
    pub means: RawFrame,
    /// Mean voiced log energy minus the silence threshold, averaged over the corpus's clips
    /// (log-energy units, natural log of mean square).
    pub energy_above_threshold: f32,
    /// Voiced frames after which the stream's means weigh as much as the priors.
    pub weight_frames: f32,
}

impl StreamPriors {
    /// Priors from the clips of a corpus: each clip's own means and silence threshold as the
    /// batch analysis computes them (clips without a voiced frame left out), averaged with
    /// every clip weighing the same. `None` when no clip is given.
    pub fn from_clips(clips: impl IntoIterator<Item = (RawFrame, f32)>) -> Option<Self> {
        let mut sum = [0.0f64; RAW_DIMS];
        let mut count = 0u32;
        for (means, threshold) in clips {
            sum[0] += f64::from(means[0] - threshold);
            for (s, &m) in sum.iter_mut().zip(&means).skip(1) {
                *s += f64::from(m);
            }
            count += 1;
        }
        if count == 0 {
            return None;
        }
        let mean = sum.map(|s| (s / f64::from(count)) as f32);
        let mut means = mean;
        means[0] = 0.0;
        Some(Self {
            means,
            energy_above_threshold: mean[0],
            weight_frames: DEFAULT_PRIOR_WEIGHT_FRAMES,
        })
    }

    /// Checks that every number is finite and the weight positive.
    pub fn validate(&self) -> Result<(), FeatureError> {
        let finite = self.means.iter().all(|m| m.is_finite())
            && self.energy_above_threshold.is_finite()
            && self.weight_frames.is_finite();
        if !finite || self.weight_frames < 0.0 {
            return Err(FeatureError::InvalidConfig {
                field: "StreamPriors",
                reason: format!(
                    "means and energy must be finite and the weight >= 0 (weight {})",
                    self.weight_frames
                ),
            });
        }
        Ok(())
    }

    /// The means to subtract after `voiced_frames` frames went into `stream` (the stream's own
    /// running means), with the current silence `threshold`.
    pub fn blend(&self, stream: &RawFrame, voiced_frames: u64, threshold: f32) -> RawFrame {
        let n = voiced_frames as f32;
        let w = if n + self.weight_frames > 0.0 {
            n / (n + self.weight_frames)
        } else {
            1.0
        };
        let mut prior = self.means;
        prior[0] = threshold + self.energy_above_threshold;
        let mut out = [0.0f32; RAW_DIMS];
        for ((o, &s), &p) in out.iter_mut().zip(stream).zip(&prior) {
            *o = w * s + (1.0 - w) * p;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priors_average_clips_and_energy_is_relative_to_the_threshold() {
        let mut a = [1.0f32; RAW_DIMS];
        a[0] = -3.0;
        let mut b = [3.0f32; RAW_DIMS];
        b[0] = -9.0;
        let p = StreamPriors::from_clips([(a, -6.0), (b, -14.0)]).expect("clips");
        assert_eq!(p.means[1], 2.0);
        assert_eq!(p.means[12], 2.0);
        assert_eq!(p.energy_above_threshold, 4.0);
        // No voiced frame yet: the priors, energy placed above the stream's threshold.
        let m = p.blend(&[0.0; RAW_DIMS], 0, -20.0);
        assert_eq!(m[0], -16.0);
        assert_eq!(m[5], 2.0);
        // After weight_frames voiced frames, half and half.
        let m = p.blend(&[4.0; RAW_DIMS], p.weight_frames as u64, -20.0);
        assert_eq!(m[5], 3.0);
        assert_eq!(m[0], -6.0);
        assert!(StreamPriors::from_clips([]).is_none());
    }

    #[test]
    fn validation_refuses_non_finite_priors() {
        let mut p = StreamPriors {
            means: [0.0; RAW_DIMS],
            energy_above_threshold: 1.0,
            weight_frames: 50.0,
        };
        assert!(p.validate().is_ok());
        p.means[3] = f32::NAN;
        assert!(p.validate().is_err());
        p.means[3] = 0.0;
        p.weight_frames = -1.0;
        assert!(p.validate().is_err());
    }
}
