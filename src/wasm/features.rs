//! The acoustic front end for JavaScript over a whole buffer: batch ([`analyse`]) and streaming
//! ([`StreamingFrontEnd`] fed in fixed-size blocks, adaptive means as in live synthesis).
//!
//! The benchmarks (`bench/node-wasm.mjs`, `bench/web/worker.js`) time feature extraction in wasm
//! with it, so the samples are copied into wasm memory once ([`FeatureExtractor::set_samples`])
//! and the timed calls cross the boundary once per run, as `benches/pipeline.rs` does natively.

use wasm_bindgen::prelude::*;

use crate::decoding::realtime;
use crate::features::{
    analyse, FeatureError, FrontEndConfig, Normalisation, StreamFrame, StreamingFrontEnd,
    FEATURE_DIMS,
};
use crate::model::{from_bytes, ModelError};

/// Why a [`FeatureExtractor`] could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum ExtractorError {
    /// The model bytes given for the front-end configuration did not parse.
    #[error("FeatureExtractor: model: {0}")]
    Model(#[from] ModelError),
    /// The front end refused the rate, the configuration or a sample.
    #[error("FeatureExtractor: {0}")]
    Features(#[from] FeatureError),
    /// A streaming block of zero samples would never consume the input.
    #[error("FeatureExtractor: streaming block size must be at least 1 sample, got 0")]
    EmptyBlock,
    /// The adaptive normalisation needs a positive, finite time constant.
    #[error("FeatureExtractor: adaptive time constant must be positive and finite, got {0} s")]
    TimeConstant(f32),
}

fn js_err(e: ExtractorError) -> JsError {
    JsError::new(&e.to_string())
}

/// Batch and streaming feature extraction of one buffer of mono samples at a fixed rate.
#[wasm_bindgen]
pub struct FeatureExtractor {
    config: FrontEndConfig,
    sample_rate: u32,
    streaming: StreamingFrontEnd,
    samples: Vec<f32>,
}

#[wasm_bindgen]
impl FeatureExtractor {
    /// A front end at `sample_rate` Hz with the configuration stored in `model_bytes` (a `.lsm`
    /// file, so the numbers match what that model decodes) or the default configuration when
    /// absent. Streaming normalises with running means of time constant `adaptive_seconds`
    /// (default: that of live synthesis).
    #[wasm_bindgen(constructor)]
    pub fn new(
        sample_rate: u32,
        model_bytes: Option<Vec<u8>>,
        adaptive_seconds: Option<f32>,
    ) -> Result<FeatureExtractor, JsError> {
        Self::build(sample_rate, model_bytes.as_deref(), adaptive_seconds).map_err(js_err)
    }

    /// Copies `samples` into wasm memory, replacing the previous buffer; later runs read them
    /// from there.
    pub fn set_samples(&mut self, samples: &[f32]) {
        self.samples.clear();
        self.samples.extend_from_slice(samples);
    }

    /// Number of samples held.
    pub fn sample_count(&self) -> usize {
        self.samples.len()
    }

    /// Sample rate in Hz.
    pub fn sample_rate(&self) -> u32 {
        self.sample_rate
    }

    /// Numbers per feature frame in [`batch_features`](Self::batch_features) and
    /// [`streaming_features`](Self::streaming_features).
    pub fn feature_dims(&self) -> usize {
        FEATURE_DIMS
    }

    /// Batch analysis of the held samples; returns the number of feature frames.
    pub fn batch(&self) -> Result<usize, JsError> {
        self.run_batch(|_| {}).map_err(js_err)
    }

    /// Batch analysis of the held samples; returns the features, [`FEATURE_DIMS`] per frame.
    pub fn batch_features(&self) -> Result<Vec<f32>, JsError> {
        let mut out = Vec::new();
        self.run_batch(|f| out.extend_from_slice(f))
            .map_err(js_err)?;
        Ok(out)
    }

    /// Streams the held samples through the front end from its initial state, `block` samples
    /// per push, then flushes the end; returns the number of feature frames.
    pub fn streaming(&mut self, block: usize) -> Result<usize, JsError> {
        self.run_streaming(block, |_| {}).map_err(js_err)
    }

    /// As [`streaming`](Self::streaming), returning the features, [`FEATURE_DIMS`] per frame.
    pub fn streaming_features(&mut self, block: usize) -> Result<Vec<f32>, JsError> {
        let mut out = Vec::new();
        self.run_streaming(block, |f| out.extend_from_slice(&f.features))
            .map_err(js_err)?;
        Ok(out)
    }
}

impl FeatureExtractor {
    /// [`new`](Self::new) with a Rust error (usable natively, where `JsError` is not).
    pub fn build(
        sample_rate: u32,
        model_bytes: Option<&[u8]>,
        adaptive_seconds: Option<f32>,
    ) -> Result<Self, ExtractorError> {
        let config = match model_bytes {
            Some(bytes) => from_bytes(bytes)?.frontend,
            None => FrontEndConfig::default(),
        };
        let norm = match adaptive_seconds {
            None => realtime::adaptive(),
            Some(s) if s.is_finite() && s > 0.0 => Normalisation::Adaptive { time_constant_s: s },
            Some(s) => return Err(ExtractorError::TimeConstant(s)),
        };
        let streaming = StreamingFrontEnd::new(sample_rate, &config, norm)?;
        Ok(Self {
            config,
            sample_rate,
            streaming,
            samples: Vec::new(),
        })
    }

    /// Batch analysis; every feature frame goes to `sink`; returns the frame count.
    pub fn run_batch(&self, mut sink: impl FnMut(&[f32])) -> Result<usize, ExtractorError> {
        let analysis = analyse(&self.samples, self.sample_rate, &self.config)?;
        for f in &analysis.features {
            sink(f);
        }
        Ok(analysis.features.len())
    }

    /// Streaming in blocks of `block` samples from the initial state; every frame goes to
    /// `sink`; returns the frame count.
    pub fn run_streaming(
        &mut self,
        block: usize,
        mut sink: impl FnMut(&StreamFrame),
    ) -> Result<usize, ExtractorError> {
        if block == 0 {
            return Err(ExtractorError::EmptyBlock);
        }
        self.streaming.reset();
        let mut frames = 0usize;
        let mut counted = |f: &StreamFrame| {
            frames += 1;
            sink(f);
        };
        for chunk in self.samples.chunks(block) {
            self.streaming.push(chunk, &mut counted);
        }
        self.streaming.finish(&mut counted);
        Ok(frames)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::synthetic::speech_like;

    #[test]
    fn batch_and_streaming_equal_the_core_front_end() {
        let rate = 48_000;
        let samples = speech_like(rate, 1.5, 11);
        let mut ex = FeatureExtractor::build(rate, None, None).unwrap();
        ex.set_samples(&samples);
        let cfg = FrontEndConfig::default();
        let analysis = analyse(&samples, rate, &cfg).unwrap();
        let mut batch = Vec::new();
        assert_eq!(ex.run_batch(|f| batch.push(f.to_vec())).unwrap(), 150);
        let expected: Vec<Vec<f32>> = analysis.features.iter().map(|f| f.to_vec()).collect();
        assert_eq!(batch, expected);

        let mut core = StreamingFrontEnd::new(rate, &cfg, realtime::adaptive()).unwrap();
        let mut core_frames = Vec::new();
        let mut sink = |f: &StreamFrame| core_frames.push(f.features);
        for chunk in samples.chunks(128) {
            core.push(chunk, &mut sink);
        }
        core.finish(&mut sink);
        for _ in 0..2 {
            // Each run starts from the initial state, so repeated runs agree.
            let mut frames = Vec::new();
            let n = ex.run_streaming(128, |f| frames.push(f.features)).unwrap();
            assert_eq!(n, core_frames.len());
            assert_eq!(frames, core_frames);
        }
    }

    #[test]
    fn bad_arguments_are_refused_with_a_reason() {
        assert!(matches!(
            FeatureExtractor::build(1_000, None, None),
            Err(ExtractorError::Features(
                FeatureError::UnsupportedSampleRate { .. }
            ))
        ));
        assert!(matches!(
            FeatureExtractor::build(16_000, None, Some(0.0)),
            Err(ExtractorError::TimeConstant(_))
        ));
        assert!(matches!(
            FeatureExtractor::build(16_000, Some(b"not a model"), None),
            Err(ExtractorError::Model(_))
        ));
        let mut ex = FeatureExtractor::build(16_000, None, None).unwrap();
        ex.set_samples(&[0.0; 1600]);
        assert!(matches!(
            ex.run_streaming(0, |_| {}),
            Err(ExtractorError::EmptyBlock)
        ));
        ex.set_samples(&[0.0, f32::NAN, 0.0]);
        assert!(matches!(
            ex.run_batch(|_| {}),
            Err(ExtractorError::Features(FeatureError::NonFiniteSample {
                index: 1,
                ..
            }))
        ));
    }
}
