//! Errors of the acoustic front end.

use thiserror::Error;

/// Lowest sample rate the front end accepts, in Hz.
pub const MIN_SAMPLE_RATE: u32 = 8_000;
/// Highest sample rate the front end accepts, in Hz.
pub const MAX_SAMPLE_RATE: u32 = 192_000;

/// What went wrong when computing features.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FeatureError {
    /// The sample rate lies outside 8 kHz ..= 192 kHz.
    #[error("unsupported sample rate {rate} Hz: the front end accepts {MIN_SAMPLE_RATE}..={MAX_SAMPLE_RATE} Hz")]
    UnsupportedSampleRate {
        /// The rate that was given.
        rate: u32,
    },
    /// A sample is NaN or infinite (batch analysis only; streaming replaces such samples by 0).
    #[error("sample {index} is not finite ({value}); the front end needs finite samples")]
    NonFiniteSample {
        /// Index of the first offending sample in the input.
        index: usize,
        /// Its value (NaN, inf or -inf).
        value: f32,
    },
    /// A configuration field has a value the front end cannot work with.
    #[error("invalid front-end configuration: `{field}` {reason}")]
    InvalidConfig {
        /// Name of the field in [`FrontEndConfig`](super::FrontEndConfig) or [`Normalisation`](super::Normalisation).
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}

/// Rejects sample rates the front end does not support.
pub fn check_sample_rate(rate: u32) -> Result<(), FeatureError> {
    if (MIN_SAMPLE_RATE..=MAX_SAMPLE_RATE).contains(&rate) {
        Ok(())
    } else {
        Err(FeatureError::UnsupportedSampleRate { rate })
    }
}
