//! Acoustic front end: 12 MFCC and log energy every 10 ms, silence threshold, mean
//! normalisation and the 27-D expansion into the paper's five feature groups; offline
//! ([`analyse`]) and streaming ([`StreamingFrontEnd`]).
//!
//! Features do not depend on the sample rate (8..=192 kHz): the filter bank, the pre-emphasis
//! gain and the energy are defined in Hz and mean-square units, and the bands stop at 8 kHz (or
//! at Nyquist when that is lower: see [`FrontEndConfig::is_narrowband`]). Native and wasm builds
//! compute bit-identical numbers (`libm`, scalar FFT). `docs/frontend.md` has the details and
//! the measured tolerances.

mod analyser;
mod batch;
mod config;
mod deltas;
mod error;
mod fft;
mod filterbank;
mod normalise;
mod priors;
mod silence;
mod streaming;
pub mod synthetic;
mod timing;
mod vtln;
mod vtln_live;

pub use analyser::FrameAnalyser;
pub use batch::{analyse, analyse_warped, analyse_warps, raw_frames, raw_frames_warped, Analysis};
pub use config::{FrontEndConfig, MeanScope, SilenceConfig, PRE_EMPHASIS_REFERENCE_HZ};
pub use deltas::{expand, DeltaKernel};
pub use error::{FeatureError, MAX_SAMPLE_RATE, MIN_SAMPLE_RATE};
pub use filterbank::{hz_to_mel, mel_to_hz};
pub use normalise::{
    compute_means, compute_spread, normalise, scales_for, subtract, Normalisation,
    CALIBRATION_SECONDS, MIN_SPREAD,
};
pub use priors::{StreamPriors, DEFAULT_PRIOR_WEIGHT_FRAMES};
pub use silence::{
    db_to_log_energy, log_energy_to_db, silence_threshold, EnergyHistogram, FadingHistogram,
    LoneMode,
};
pub use streaming::{StreamFrame, StreamingFrontEnd};
pub use timing::{frame_count, FrameTiming};
pub use vtln::{
    check_warp, default_warp_grid, warp_grid, warp_hz, MAX_WARP, MIN_WARP, WARP_KNEE_FRACTION,
};
pub use vtln_live::{LiveWarpSettings, WarpReference};

/// Dimensions of a raw frame: `[log_energy, c1..c12]`.
pub const RAW_DIMS: usize = 13;
/// Dimensions of a feature frame.
pub const FEATURE_DIMS: usize = 27;
/// Sizes of the five feature groups: `E dE ddE | c1..c5 | c6..c12 | dc1..dc6 | ddc1..ddc6`.
pub const GROUP_DIMS: [usize; 5] = [3, 5, 7, 6, 6];
/// Offset of each group in a [`FeatureFrame`].
pub const GROUP_OFFSETS: [usize; 5] = [0, 3, 8, 15, 21];

/// `[log_energy, c1..c12]`; log energy is the natural log of the mean-square power below the
/// filter bank's upper edge.
pub type RawFrame = [f32; RAW_DIMS];
/// `E dE ddE | c1..c5 | c6..c12 | dc1..dc6 | ddc1..ddc6`, mean-normalised.
pub type FeatureFrame = [f32; FEATURE_DIMS];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_tile_the_feature_frame() {
        let mut offset = 0;
        for (dims, start) in GROUP_DIMS.iter().zip(GROUP_OFFSETS) {
            assert_eq!(start, offset);
            offset += dims;
        }
        assert_eq!(offset, FEATURE_DIMS);
    }
}
