//! Offline analysis of a whole input.

use super::analyser::FrameAnalyser;
use super::config::FrontEndConfig;
use super::deltas::expand;
use super::error::FeatureError;
use super::normalise::{compute_means, compute_spread, normalise, scales_for};
use super::silence::silence_threshold;
use super::timing::FrameTiming;
use super::vtln::check_warp;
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
    let mut per_warp = raw_frames_warped(samples, sample_rate, cfg, &[1.0])?;
    Ok(per_warp.pop().unwrap_or_default())
}

/// [`raw_frames`] under each of the frequency warps `warps` (vocal-tract-length normalisation,
/// [`super::vtln`]), one FFT per frame serving them all: element `i` holds the frames for
/// `warps[i]`. A warp of exactly 1 gives exactly [`raw_frames`].
pub fn raw_frames_warped(
    samples: &[f32],
    sample_rate: u32,
    cfg: &FrontEndConfig,
    warps: &[f32],
) -> Result<Vec<Vec<RawFrame>>, FeatureError> {
    cfg.validate_for_rate(sample_rate)?;
    if warps.is_empty() {
        return Err(FeatureError::InvalidConfig {
            field: "warp",
            reason: "no warp factor given".into(),
        });
    }
    for &alpha in warps {
        check_warp(alpha)?;
    }
    if let Some((index, &value)) = samples.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(FeatureError::NonFiniteSample { index, value });
    }
    let timing = FrameTiming::new(sample_rate, cfg);
    let mut analyser = FrameAnalyser::with_warps(sample_rate, cfg, warps, 0);
    let count = timing.frame_count(samples.len() as u64);
    let mut window = vec![0.0f32; timing.buffer_len()];
    let mut frames = vec![Vec::with_capacity(count as usize); warps.len()];
    let mut candidates = vec![[0.0f32; super::RAW_DIMS]; warps.len()];
    for k in 0..count {
        fill_window(&mut window, samples, timing.window_start(k));
        let first = analyser.analyse(&window, timing.phase(k));
        if warps.len() > 1 {
            analyser.candidate_frames(&mut candidates);
        } else {
            candidates[0] = first;
        }
        for (out, raw) in frames.iter_mut().zip(&candidates) {
            out.push(*raw);
        }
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
    Ok(analysis_of(raw, cfg))
}

/// [`analyse`] with the frequency axis warped by `warp` (vocal-tract-length normalisation,
/// [`super::vtln`]); `warp = 1` gives exactly [`analyse`].
pub fn analyse_warped(
    samples: &[f32],
    sample_rate: u32,
    cfg: &FrontEndConfig,
    warp: f32,
) -> Result<Analysis, FeatureError> {
    let mut all = analyse_warps(samples, sample_rate, cfg, &[warp])?;
    Ok(all.pop().expect("one warp gives one analysis"))
}

/// [`analyse`] under each of `warps`, from one FFT per frame: element `i` for `warps[i]`. The
/// energies, the silence threshold and the voiced frames are the same in all of them.
pub fn analyse_warps(
    samples: &[f32],
    sample_rate: u32,
    cfg: &FrontEndConfig,
    warps: &[f32],
) -> Result<Vec<Analysis>, FeatureError> {
    Ok(raw_frames_warped(samples, sample_rate, cfg, warps)?
        .into_iter()
        .map(|raw| analysis_of(raw, cfg))
        .collect())
}

/// The rest of [`analyse`] once the raw frames are known.
fn analysis_of(raw: Vec<RawFrame>, cfg: &FrontEndConfig) -> Analysis {
    let energies: Vec<f32> = raw.iter().map(|f| f[0]).collect();
    let threshold = silence_threshold(&energies, cfg);
    let voiced: Vec<bool> = energies.iter().map(|&e| e >= threshold).collect();
    let means = compute_means(&raw, &voiced, cfg.mean_scope);
    let spread = compute_spread(&raw, &voiced, cfg.mean_scope, &means);
    let scales = scales_for(&spread, cfg.normalise_variance);
    let normalised: Vec<RawFrame> = raw.iter().map(|f| normalise(f, &means, &scales)).collect();
    let features = expand(&normalised, cfg);
    Analysis {
        raw,
        features,
        voiced,
        threshold,
        means,
        spread,
        scales,
    }
}
