//! Offline analysis of a whole input.

use super::analyser::FrameAnalyser;
use super::config::FrontEndConfig;
use super::deltas::expand;
use super::error::FeatureError;
use super::normalise::{compute_means, compute_spread, normalise, scales_for};
use super::silence::silence_threshold;
use super::timing::FrameTiming;
use super::{FeatureFrame, RawFrame};

/// Everything the offline front end computes for one input.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// Raw frames `[log_energy, c1..c12]`, one per 10 ms, not normalised.
    pub raw: Vec<RawFrame>,
    /// Mean-normalised 27-D feature frames.
    pub features: Vec<FeatureFrame>,
    /// Per frame: log energy at or above `threshold`.
    pub voiced: Vec<bool>,
    /// Silence threshold on log energy (natural log of mean square).
    pub threshold: f32,
    /// The means that were subtracted (`[log_energy, c1..c12]`).
    pub means: RawFrame,
    /// Standard deviations about `means` over the same frames (at least
    /// [`MIN_SPREAD`](super::MIN_SPREAD)); computed whether or not they are applied.
    pub spread: RawFrame,
    /// What the mean-free features were multiplied by: `1 / spread` with
    /// [`FrontEndConfig::normalise_variance`], else ones.
    pub scales: RawFrame,
}

/// Raw frames of `samples` (mono, any rate in 8..=192 kHz). Windows reaching outside the input
/// are zero-padded; there is one frame per frame step whose centre lies inside the input.
pub fn raw_frames(
    samples: &[f32],
    sample_rate: u32,
    cfg: &FrontEndConfig,
) -> Result<Vec<RawFrame>, FeatureError> {
    cfg.validate_for_rate(sample_rate)?;
    if let Some((index, &value)) = samples.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(FeatureError::NonFiniteSample { index, value });
    }
    let timing = FrameTiming::new(sample_rate, cfg);
    let mut analyser = FrameAnalyser::new(sample_rate, cfg);
    let count = timing.frame_count(samples.len() as u64);
    let mut window = vec![0.0f32; timing.buffer_len()];
    let mut frames = Vec::with_capacity(count as usize);
    for k in 0..count {
        fill_window(&mut window, samples, timing.window_start(k));
        frames.push(analyser.analyse(&window, timing.phase(k)));
    }
    Ok(frames)
}

/// Copies `samples[start .. start + window.len()]` into `window`, zero outside the input.
fn fill_window(window: &mut [f32], samples: &[f32], start: i64) {
    for (j, slot) in window.iter_mut().enumerate() {
        let pos = start + j as i64;
        *slot = if pos >= 0 && (pos as usize) < samples.len() {
            samples[pos as usize]
        } else {
            0.0
        };
    }
}

/// Offline front end: raw frames, silence threshold from their energy histogram, voiced mask,
/// means (and spread) over `cfg.mean_scope`, and the normalised 27-D features.
pub fn analyse(
    samples: &[f32],
    sample_rate: u32,
    cfg: &FrontEndConfig,
) -> Result<Analysis, FeatureError> {
    let raw = raw_frames(samples, sample_rate, cfg)?;
    let energies: Vec<f32> = raw.iter().map(|f| f[0]).collect();
    let threshold = silence_threshold(&energies, cfg);
    let voiced: Vec<bool> = energies.iter().map(|&e| e >= threshold).collect();
    let means = compute_means(&raw, &voiced, cfg.mean_scope);
    let spread = compute_spread(&raw, &voiced, cfg.mean_scope, &means);
    let scales = scales_for(&spread, cfg.normalise_variance);
    let normalised: Vec<RawFrame> = raw.iter().map(|f| normalise(f, &means, &scales)).collect();
    let features = expand(&normalised, cfg);
    Ok(Analysis {
        raw,
        features,
        voiced,
        threshold,
        means,
        spread,
        scales,
    })
}
