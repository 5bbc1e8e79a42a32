//! Mean normalisation (paper, section 3.2 and 4.3): subtract the input's mean energy and MFCCs;
//! beyond the paper, optionally divide by their standard deviations as well
//! ([`FrontEndConfig::normalise_variance`](super::FrontEndConfig::normalise_variance)).

use serde::{Deserialize, Serialize};

use super::config::MeanScope;
use super::error::FeatureError;
use super::{RawFrame, RAW_DIMS};

/// How a [`StreamingFrontEnd`](super::StreamingFrontEnd) obtains its means and silence threshold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Normalisation {
    /// Known in advance, e.g. from [`analyse`](super::analyse) of earlier speech by the same
    /// speaker and microphone. Streaming output then equals the batch output exactly.
    Fixed {
        /// Means to subtract (`[log_energy, c1..c12]`).
        means: RawFrame,
        /// Silence threshold on log energy.
        threshold: f32,
        /// Factors the mean-free features are multiplied by: the reciprocal standard deviations
        /// with variance normalisation, else ones ([`Analysis::scales`](super::Analysis::scales)).
        #[serde(default = "unit_scales")]
        scales: RawFrame,
    },
    /// The first `seconds` of input give the threshold and the means, computed exactly as the
    /// batch analysis would on those frames. Until then frames are flagged `calibrating` and
    /// normalised with provisional values (the stream's running means blended with the model's
    /// [`StreamPriors`](super::StreamPriors)); the decoder already decodes them.
    Calibrate {
        /// Length of the calibration period.
        seconds: f32,
    },
    /// The paper's real-time mode: as [`Calibrate`](Self::Calibrate), but the calibration
    /// frames are also flagged `muted` and the decoders show the closed mouth until it ends.
    WaitingCalibration {
        /// Length of the calibration period.
        seconds: f32,
    },
    /// No calibration: running means (exponential, after a plain average for the first
    /// `time_constant_s`, blended with the model's priors while few voiced frames are in) and a
    /// threshold from an energy histogram that fades with the same time constant. Nothing is
    /// provisional: frames are decoded from the first one.
    Adaptive {
        /// Time constant of the running means and of the fading histogram, in seconds.
        time_constant_s: f32,
    },
}

/// Seconds a calibration or an adaptive time constant may take.
pub const CALIBRATION_SECONDS: std::ops::RangeInclusive<f32> = 0.1..=600.0;

fn unit_scales() -> RawFrame {
    [1.0; RAW_DIMS]
}

impl Normalisation {
    /// Fixed normalisation with what the batch analysis of earlier speech computed: the same
    /// means, threshold and scales, so streaming reproduces that analysis exactly.
    pub fn fixed_from(analysis: &super::Analysis) -> Self {
        Normalisation::Fixed {
            means: analysis.means,
            threshold: analysis.threshold,
            scales: analysis.scales,
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), FeatureError> {
        let bad = |field, value: f32| FeatureError::InvalidConfig {
            field,
            reason: format!(
                "is {value}, must lie in {}..={} seconds",
                CALIBRATION_SECONDS.start(),
                CALIBRATION_SECONDS.end()
            ),
        };
        match *self {
            Normalisation::Fixed {
                means,
                threshold,
                scales,
            } => {
                if means.iter().all(|m| m.is_finite())
                    && threshold.is_finite()
                    && scales.iter().all(|s| s.is_finite() && *s > 0.0)
                {
                    Ok(())
                } else {
                    Err(FeatureError::InvalidConfig {
                        field: "Normalisation::Fixed",
                        reason: "means and threshold must be finite, scales finite and positive"
                            .into(),
                    })
                }
            }
            Normalisation::Calibrate { seconds } if !CALIBRATION_SECONDS.contains(&seconds) => {
                Err(bad("Normalisation::Calibrate::seconds", seconds))
            }
            Normalisation::WaitingCalibration { seconds }
                if !CALIBRATION_SECONDS.contains(&seconds) =>
            {
                Err(bad("Normalisation::WaitingCalibration::seconds", seconds))
            }
            Normalisation::Adaptive { time_constant_s }
                if !CALIBRATION_SECONDS.contains(&time_constant_s) =>
            {
                Err(bad(
                    "Normalisation::Adaptive::time_constant_s",
                    time_constant_s,
                ))
            }
            _ => Ok(()),
        }
    }
}

/// Mean of the frames selected by `scope`: voiced frames (all frames when none is voiced), or
/// all frames. Zero for no frames. Sums in f64 in frame order, so the result is deterministic.
pub fn compute_means(raw: &[RawFrame], voiced: &[bool], scope: MeanScope) -> RawFrame {
    mean_of(selected(raw, voiced, scope))
}

/// The frames of `raw` that `scope` selects: the voiced ones (all when none is), or all.
fn selected<'a>(
    raw: &'a [RawFrame],
    voiced: &'a [bool],
    scope: MeanScope,
) -> impl Iterator<Item = &'a RawFrame> {
    let any_voiced = voiced.iter().any(|&v| v);
    raw.iter()
        .zip(voiced.iter().chain(std::iter::repeat(&false)))
        .filter(move |(_, &v)| scope == MeanScope::AllFrames || !any_voiced || v)
        .map(|(f, _)| f)
}

/// The frames of `raw` that `scope` selects with the voiced test `energy >= threshold`.
fn selected_by_threshold(
    raw: &[RawFrame],
    threshold: f32,
    scope: MeanScope,
) -> impl Iterator<Item = &RawFrame> {
    let any_voiced = raw.iter().any(|f| f[0] >= threshold);
    raw.iter()
        .filter(move |f| scope == MeanScope::AllFrames || !any_voiced || f[0] >= threshold)
}

/// Smallest standard deviation variance normalisation divides by. The voiced spread of real
/// speech is far larger (the test fixture's: 1.4 in log energy, 15-38 in the liftered
/// cepstra); the floor keeps a steady tone or near-constant input from being magnified into
/// noise.
pub const MIN_SPREAD: f32 = 0.05;

/// Standard deviations about `means` of the frames selected as for [`compute_means`], each at
/// least [`MIN_SPREAD`]. Sums in f64 in frame order, so the result is deterministic.
pub fn compute_spread(
    raw: &[RawFrame],
    voiced: &[bool],
    scope: MeanScope,
    means: &RawFrame,
) -> RawFrame {
    spread_of(selected(raw, voiced, scope), means)
}

fn spread_of<'a>(frames: impl Iterator<Item = &'a RawFrame>, means: &RawFrame) -> RawFrame {
    let mut sum = [0.0f64; RAW_DIMS];
    let mut count = 0u64;
    for f in frames {
        for ((s, &x), &m) in sum.iter_mut().zip(f).zip(means) {
            let d = f64::from(x) - f64::from(m);
            *s += d * d;
        }
        count += 1;
    }
    let mut spread = [MIN_SPREAD; RAW_DIMS];
    if count > 0 {
        for (out, s) in spread.iter_mut().zip(sum) {
            *out = (libm::sqrt(s / count as f64) as f32).max(MIN_SPREAD);
        }
    }
    spread
}

/// The factors [`normalise`] multiplies by: `1 / spread` with variance normalisation, else ones.
pub fn scales_for(spread: &RawFrame, normalise_variance: bool) -> RawFrame {
    if normalise_variance {
        spread.map(|s| 1.0 / s.max(MIN_SPREAD))
    } else {
        [1.0; RAW_DIMS]
    }
}

/// Means over the frames of `raw` selected by `scope` with the voiced test `energy >= threshold`.
pub(crate) fn compute_means_with_threshold(
    raw: &[RawFrame],
    threshold: f32,
    scope: MeanScope,
) -> RawFrame {
    mean_of(selected_by_threshold(raw, threshold, scope))
}

/// [`compute_spread`] with the voiced test `energy >= threshold`.
pub(crate) fn compute_spread_with_threshold(
    raw: &[RawFrame],
    threshold: f32,
    scope: MeanScope,
    means: &RawFrame,
) -> RawFrame {
    spread_of(selected_by_threshold(raw, threshold, scope), means)
}

fn mean_of<'a>(frames: impl Iterator<Item = &'a RawFrame>) -> RawFrame {
    let mut sum = [0.0f64; RAW_DIMS];
    let mut count = 0u64;
    for f in frames {
        for (s, &x) in sum.iter_mut().zip(f) {
            *s += f64::from(x);
        }
        count += 1;
    }
    let mut mean = [0.0f32; RAW_DIMS];
    if count > 0 {
        for (m, s) in mean.iter_mut().zip(sum) {
            *m = (s / count as f64) as f32;
        }
    }
    mean
}

/// Subtracts `means` from every dimension of `frame`.
pub fn subtract(frame: &RawFrame, means: &RawFrame) -> RawFrame {
    let mut out = *frame;
    for (x, m) in out.iter_mut().zip(means) {
        *x -= m;
    }
    out
}

/// Subtracts `means` from every dimension of `frame` and multiplies by `scales` (ones without
/// variance normalisation, which leaves the difference exactly as [`subtract`] gives it).
pub fn normalise(frame: &RawFrame, means: &RawFrame, scales: &RawFrame) -> RawFrame {
    let mut out = *frame;
    for ((x, m), s) in out.iter_mut().zip(means).zip(scales) {
        *x = (*x - m) * s;
    }
    out
}

/// A running mean and mean square: the plain average of the first `horizon` frames, then an
/// exponential average with time constant `horizon` frames.
#[derive(Clone, Debug)]
pub(crate) struct RunningMeans {
    mean: [f64; RAW_DIMS],
    square: [f64; RAW_DIMS],
    count: u64,
    horizon: u64,
}

impl RunningMeans {
    /// `horizon` in frames; `u64::MAX` gives a plain cumulative average.
    pub(crate) fn new(horizon: u64) -> Self {
        Self {
            mean: [0.0; RAW_DIMS],
            square: [0.0; RAW_DIMS],
            count: 0,
            horizon: horizon.max(1),
        }
    }

    pub(crate) fn update(&mut self, frame: &RawFrame) {
        self.count += 1;
        let alpha = 1.0 / self.count.min(self.horizon) as f64;
        for ((m, q), &x) in self.mean.iter_mut().zip(&mut self.square).zip(frame) {
            let x = f64::from(x);
            *m += alpha * (x - *m);
            *q += alpha * (x * x - *q);
        }
    }

    /// Variances of the frames averaged so far (zero before two frames).
    pub(crate) fn variances(&self) -> RawFrame {
        let mut out = [0.0f32; RAW_DIMS];
        for ((o, &m), &q) in out.iter_mut().zip(&self.mean).zip(&self.square) {
            *o = (q - m * m).max(0.0) as f32;
        }
        out
    }

    /// Moves dimension `dim` of everything averaged so far by `by` (its variance unchanged).
    pub(crate) fn shift(&mut self, dim: usize, by: f32) {
        let (old, by) = (self.mean[dim], f64::from(by));
        self.mean[dim] = old + by;
        self.square[dim] += 2.0 * old * by + by * by;
    }

    pub(crate) fn count(&self) -> u64 {
        self.count
    }

    pub(crate) fn means(&self) -> RawFrame {
        let mut out = [0.0f32; RAW_DIMS];
        for (o, &m) in out.iter_mut().zip(&self.mean) {
            *o = m as f32;
        }
        out
    }
}
