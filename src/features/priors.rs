//! Stream priors: what a live stream assumes about its speech before it has heard any.
//!
//! A stream that starts cold has no means to subtract and no idea of the speaker's level. The
//! model carries the training corpus's answer: the mean MFCCs of voiced speech and how far the
//! mean voiced log energy lies above the silence threshold (a level relative to what the stream
//! hears, so the microphone's gain does not matter). The streaming front end subtracts a blend
//! `w * stream + (1 - w) * prior` with `w = n / (n + weight_frames)` after `n` voiced frames, so
//! the first syllable is normalised by the priors and the stream's own means take over as speech
//! arrives. With variance normalisation the model also carries the clips' mean variances, and
//! the stream divides by the square root of the same blend of its own running variances and
//! these.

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
    /// Variances of voiced frames about their clip's means, `[log_energy, c1..c12]`, averaged
    /// over the corpus's clips (model format 4; ones when read from an older model, which
    /// never normalises variance).
    pub variances: RawFrame,
}

impl StreamPriors {
    /// Priors from the clips of a corpus: each clip's own means, silence threshold and spread
    /// (standard deviations) as the batch analysis computes them (clips without a voiced frame
    /// left out), averaged with every clip weighing the same. `None` when no clip is given.
    pub fn from_clips(clips: impl IntoIterator<Item = (RawFrame, f32, RawFrame)>) -> Option<Self> {
        let mut sum = [0.0f64; RAW_DIMS];
        let mut square = [0.0f64; RAW_DIMS];
        let mut count = 0u32;
        for (means, threshold, spread) in clips {
            sum[0] += f64::from(means[0] - threshold);
            for (s, &m) in sum.iter_mut().zip(&means).skip(1) {
                *s += f64::from(m);
            }
            for (q, &d) in square.iter_mut().zip(&spread) {
                *q += f64::from(d) * f64::from(d);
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
            variances: square.map(|q| (q / f64::from(count)) as f32),
        })
    }

    /// Checks that every number is finite and the weight positive.
    pub fn validate(&self) -> Result<(), FeatureError> {
        let finite = self.means.iter().all(|m| m.is_finite())
            && self.energy_above_threshold.is_finite()
            && self.weight_frames.is_finite();
        let variances = self.variances.iter().all(|v| v.is_finite() && *v > 0.0);
        if !finite || !variances || self.weight_frames < 0.0 {
            return Err(FeatureError::InvalidConfig {
                field: "StreamPriors",
                reason: format!(
                    "means and energy must be finite, variances finite and positive, and the \
                     weight >= 0 (weight {})",
                    self.weight_frames
                ),
            });
        }
        Ok(())
    }

    /// Weight of the stream's own estimates after `voiced_frames` voiced frames.
    fn stream_weight(&self, voiced_frames: u64) -> f32 {
        let n = voiced_frames as f32;
        if n + self.weight_frames > 0.0 {
            n / (n + self.weight_frames)
        } else {
            1.0
        }
    }

    /// The variance-normalisation factors after `voiced_frames` frames went into `stream` (the
    /// stream's own running variances): `1 / sqrt(w * stream + (1 - w) * prior)`, with the
    /// weight of [`blend`](Self::blend), each standard deviation at least
    /// [`MIN_SPREAD`](super::MIN_SPREAD).
    pub fn blend_scales(&self, stream: &RawFrame, voiced_frames: u64) -> RawFrame {
        let w = self.stream_weight(voiced_frames);
        let mut out = [1.0f32; RAW_DIMS];
        for ((o, &s), &p) in out.iter_mut().zip(stream).zip(&self.variances) {
            let spread = libm::sqrtf(w * s + (1.0 - w) * p).max(super::MIN_SPREAD);
            *o = 1.0 / spread;
        }
        out
    }

    /// The means to subtract after `voiced_frames` frames went into `stream` (the stream's own
    /// running means), with the current silence `threshold`.
    pub fn blend(&self, stream: &RawFrame, voiced_frames: u64, threshold: f32) -> RawFrame {
        let w = self.stream_weight(voiced_frames);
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
        let p = StreamPriors::from_clips([(a, -6.0, [1.0; RAW_DIMS]), (b, -14.0, [3.0; RAW_DIMS])])
            .expect("clips");
        // Variances average as variances: (1 + 9) / 2.
        assert_eq!(p.variances[7], 5.0);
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
            variances: [1.0; RAW_DIMS],
        };
        assert!(p.validate().is_ok());
        p.means[3] = f32::NAN;
        assert!(p.validate().is_err());
        p.means[3] = 0.0;
        p.weight_frames = -1.0;
        assert!(p.validate().is_err());
        p.weight_frames = 50.0;
        p.variances[2] = 0.0;
        assert!(p.validate().is_err());
    }

    #[test]
    fn scales_blend_variances_from_the_prior_to_the_stream() {
        let p = StreamPriors {
            means: [0.0; RAW_DIMS],
            energy_above_threshold: 1.0,
            weight_frames: 50.0,
            variances: [4.0; RAW_DIMS],
        };
        // Cold: the prior's spread (2).
        assert_eq!(p.blend_scales(&[0.0; RAW_DIMS], 0)[3], 0.5);
        // After 50 voiced frames of a stream with variance 16: sqrt(10).
        let s = p.blend_scales(&[16.0; RAW_DIMS], 50)[3];
        assert!((s - 1.0 / 10f32.sqrt()).abs() < 1e-6);
        // A flat stream cannot push the spread under the floor.
        let flat = StreamPriors {
            variances: [1e-9; RAW_DIMS],
            ..p
        };
        assert_eq!(
            flat.blend_scales(&[0.0; RAW_DIMS], 1000)[0],
            1.0 / crate::features::MIN_SPREAD
        );
    }
}
