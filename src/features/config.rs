//! Front-end parameters and their validation.

use serde::{Deserialize, Serialize};

use super::error::{check_sample_rate, FeatureError};

/// The rate at which [`FrontEndConfig::pre_emphasis`] is defined. The filter
/// `y[n] = x[n] - a x[n-1]` at 16 kHz has the gain `|1 - a e^(-j 2 pi f / 16 kHz)|`, and the
/// front end applies exactly this gain at every input rate (see `docs/frontend.md`), which keeps
/// the features independent of the sample rate.
pub const PRE_EMPHASIS_REFERENCE_HZ: f64 = 16_000.0;

/// Which frames the mean normalisation averages over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MeanScope {
    /// Only frames at or above the silence threshold. The means then do not depend on how much
    /// of the input is pause, and the voiced frames (the only ones the HMMs see) are zero-mean.
    /// Falls back to all frames when no frame is voiced.
    VoicedFrames,
    /// Every frame, as the paper literally says ("the average ... of the input audio").
    AllFrames,
}

/// The silence detector: the paper's two-peak energy histogram, made robust.
///
/// All levels are in dB of mean-square power (0 dB = a full-scale square wave, so a full-scale
/// sine is -3 dB).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// A settings file may give any subset of the fields; a misspelt one is an error.
#[serde(default, deny_unknown_fields)]
pub struct SilenceConfig {
    /// Histogram bin width.
    pub bin_db: f32,
    /// Standard deviation of the Gaussian that smooths the histogram before peak picking.
    pub smoothing_db: f32,
    /// The silence peak and the voice peak must be at least this far apart.
    pub min_peak_gap_db: f32,
    /// A local maximum counts as a peak only if it reaches this fraction of the highest one.
    pub min_peak_fraction: f32,
    /// Two peaks count as two modes only if the histogram between them dips to at most this
    /// fraction of the lower peak.
    pub max_valley_ratio: f32,
    /// With a single mode, the assumed distance between the silence level and the speech level:
    /// the threshold is put half of it below (speech mode) or above (silence mode) that mode.
    pub lone_mode_gap_db: f32,
    /// A single mode at or above this level is taken as speech, below it as silence; with no
    /// usable frame at all (empty input, digital silence) this level is the threshold.
    pub lone_mode_speech_db: f32,
}

impl Default for SilenceConfig {
    fn default() -> Self {
        Self {
            bin_db: 1.0,
            smoothing_db: 2.0,
            min_peak_gap_db: 10.0,
            min_peak_fraction: 0.05,
            max_valley_ratio: 0.8,
            lone_mode_gap_db: 40.0,
            lone_mode_speech_db: -50.0,
        }
    }
}

/// Parameters of the acoustic front end. `Default` gives the paper's values (12 MFCC + log energy
/// every 10 ms) with the usual HTK choices where the paper says nothing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// A settings file may give any subset of the fields; a misspelt one is an error.
#[serde(default, deny_unknown_fields)]
pub struct FrontEndConfig {
    /// Frame step in milliseconds (frame `k` is centred at `(k + 0.5) * frame_ms`).
    pub frame_ms: f32,
    /// Analysis window length in milliseconds (Hamming).
    pub window_ms: f32,
    /// Pre-emphasis coefficient, defined at [`PRE_EMPHASIS_REFERENCE_HZ`].
    pub pre_emphasis: f32,
    /// Number of triangular mel filters.
    pub mel_bands: usize,
    /// Lower edge of the filter bank in Hz.
    pub mel_low_hz: f32,
    /// Upper edge of the filter bank in Hz; capped at the Nyquist frequency of the input.
    pub mel_high_hz: f32,
    /// Cepstral lifter `L` (HTK: `c_n *= 1 + L/2 sin(pi n / L)`); 0 disables liftering.
    pub lifter: f32,
    /// Floor on mean-square energy and on each mel band energy before the logarithm.
    pub power_floor: f32,
    /// Half-width `N` of the regression window for deltas (2N + 1 frames).
    pub delta_window: usize,
    /// Compute deltas from past frames only (no lookahead; the dynamics lag by `delta_window`
    /// frames). Otherwise the regression window is centred and costs `delta_window` frames of
    /// lookahead.
    pub causal_deltas: bool,
    /// Frames the mean normalisation averages over.
    pub mean_scope: MeanScope,
    /// Beyond the paper: also divide each of the 13 static features by its standard deviation
    /// over the same frames as the means (cepstral mean and variance normalisation, per stream),
    /// so a speaker or channel that spreads the cepstra wider or narrower than the training
    /// speaker reaches the codebooks at the training spread. See `docs/frontend.md`.
    pub normalise_variance: bool,
    /// Silence detector settings.
    pub silence: SilenceConfig,
    /// Subtract each frame's window-weighted mean before the FFT, so a DC offset (cheap
    /// converters, some microphones) does not count as energy and make pauses look voiced.
    /// librosa and HTK do not; the reference test turns it off.
    pub remove_dc: bool,
}

impl Default for FrontEndConfig {
    fn default() -> Self {
        Self {
            frame_ms: 10.0,
            window_ms: 25.0,
            pre_emphasis: 0.97,
            mel_bands: 26,
            mel_low_hz: 0.0,
            mel_high_hz: 8_000.0,
            lifter: 22.0,
            power_floor: 1e-10,
            delta_window: 2,
            causal_deltas: false,
            mean_scope: MeanScope::VoicedFrames,
            normalise_variance: false,
            silence: SilenceConfig::default(),
            remove_dc: true,
        }
    }
}

fn invalid(field: &'static str, reason: impl Into<String>) -> FeatureError {
    FeatureError::InvalidConfig {
        field,
        reason: reason.into(),
    }
}

fn check_range(field: &'static str, value: f32, lo: f32, hi: f32) -> Result<(), FeatureError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("is {value}, must lie in {lo}..={hi}"),
        ))
    }
}

impl FrontEndConfig {
    /// Checks every field, independent of the sample rate.
    pub fn validate(&self) -> Result<(), FeatureError> {
        check_range("frame_ms", self.frame_ms, 1.0, 100.0)?;
        check_range("window_ms", self.window_ms, self.frame_ms, 100.0)?;
        if !(self.pre_emphasis.is_finite() && (0.0..1.0).contains(&self.pre_emphasis)) {
            return Err(invalid(
                "pre_emphasis",
                format!("is {}, must lie in 0..1", self.pre_emphasis),
            ));
        }
        if !(13..=128).contains(&self.mel_bands) {
            return Err(invalid(
                "mel_bands",
                format!(
                    "is {}, must lie in 13..=128 (12 cepstra need 13 bands)",
                    self.mel_bands
                ),
            ));
        }
        check_range("mel_low_hz", self.mel_low_hz, 0.0, 96_000.0)?;
        check_range("mel_high_hz", self.mel_high_hz, 0.0, 96_000.0)?;
        if self.mel_high_hz <= self.mel_low_hz {
            return Err(invalid(
                "mel_high_hz",
                format!("is {}, must exceed mel_low_hz", self.mel_high_hz),
            ));
        }
        check_range("lifter", self.lifter, 0.0, 1000.0)?;
        check_range("power_floor", self.power_floor, 1e-30, 1.0)?;
        if !(1..=8).contains(&self.delta_window) {
            return Err(invalid(
                "delta_window",
                format!("is {}, must lie in 1..=8", self.delta_window),
            ));
        }
        let s = &self.silence;
        check_range("silence.bin_db", s.bin_db, 0.05, 10.0)?;
        check_range("silence.smoothing_db", s.smoothing_db, 0.0, 20.0)?;
        check_range("silence.min_peak_gap_db", s.min_peak_gap_db, 0.0, 100.0)?;
        check_range("silence.min_peak_fraction", s.min_peak_fraction, 0.0, 1.0)?;
        check_range("silence.max_valley_ratio", s.max_valley_ratio, 0.0, 1.0)?;
        check_range("silence.lone_mode_gap_db", s.lone_mode_gap_db, 0.0, 100.0)?;
        check_range(
            "silence.lone_mode_speech_db",
            s.lone_mode_speech_db,
            -200.0,
            200.0,
        )?;
        Ok(())
    }

    /// Checks the configuration together with a sample rate.
    pub fn validate_for_rate(&self, sample_rate: u32) -> Result<(), FeatureError> {
        check_sample_rate(sample_rate)?;
        self.validate()?;
        if self.effective_mel_high_hz(sample_rate) <= self.mel_low_hz {
            return Err(invalid(
                "mel_low_hz",
                format!(
                    "is {} Hz, at or above the Nyquist frequency of {sample_rate} Hz input",
                    self.mel_low_hz
                ),
            ));
        }
        Ok(())
    }

    /// The upper edge the filter bank really uses at `sample_rate`: `mel_high_hz`, or the Nyquist
    /// frequency when that is lower.
    pub fn effective_mel_high_hz(&self, sample_rate: u32) -> f32 {
        self.mel_high_hz.min(sample_rate as f32 / 2.0)
    }

    /// True when the input rate is too low for the full filter bank: the features then describe
    /// a narrower band and are not comparable with those of wideband input (see `docs/frontend.md`).
    pub fn is_narrowband(&self, sample_rate: u32) -> bool {
        (sample_rate as f32 / 2.0) < self.mel_high_hz
    }

    /// Frames of lookahead that centred deltas cost (0 with causal deltas).
    pub fn lookahead_frames(&self) -> usize {
        if self.causal_deltas {
            0
        } else {
            self.delta_window
        }
    }
}
