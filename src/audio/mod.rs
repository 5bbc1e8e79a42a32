//! Audio in: decoding files to mono samples, and a streaming level meter.
//!
//! [`Audio`] is a plain value type available on every target; only the file decoder
//! ([`decode`]) is native, because the browser decodes audio itself.

pub mod decode;
pub mod level;
pub mod transform;

#[cfg(not(target_arch = "wasm32"))]
pub use decode::{decode_bytes, decode_file, AudioError, MAX_SECONDS};

/// Mono audio: samples in [-1, 1] (nominally) at `sample_rate` Hz.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Audio {
    /// Mono samples; multi-channel input is mixed down by averaging the channels.
    pub samples: Vec<f32>,
    /// Samples per second.
    pub sample_rate: u32,
}

impl Audio {
    /// Length in seconds (0 when the rate is 0).
    pub fn seconds(&self) -> f64 {
        if self.sample_rate == 0 {
            0.0
        } else {
            self.samples.len() as f64 / f64::from(self.sample_rate)
        }
    }
}
