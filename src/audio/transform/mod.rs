//! Signal transformations that change the voice, the room, the microphone or the level of a
//! recording, for augmented training and for the cross-condition tables of `lipsync eval`.
//!
//! Every function is pure: the same input (and, where randomness is involved, the same seeded
//! generator) gives the same output. Native only; the browser never transforms audio.
//!
//! - [`change_speed`]: resampling (pitch, formants and tempo move together);
//! - [`change_tempo`]: WSOLA time stretching (pitch and formants kept);
//! - [`shift_pitch`]: both, so the duration is kept (pitch and formants move, like sox `pitch`);
//! - [`warp_formants`]: vocal-tract-length perturbation, the spectral envelope warped along the
//!   frequency axis while the harmonics (the pitch) stay;
//! - [`Biquad`], [`band_limit`], [`telephone_band`]: microphone and channel colouring;
//! - [`room_response`], [`convolve`]: reverberation through a synthetic room impulse response;
//! - [`gaussian_noise`], [`babble`], [`mix_at_snr`], [`apply_gain_db`]: noise and level.

#![cfg(not(target_arch = "wasm32"))]

mod filter;
mod formant;
mod noise;
mod resample;
mod room;
mod stretch;
#[cfg(test)]
mod test_signals;

pub use filter::{band_limit, telephone_band, Biquad};
pub use formant::warp_formants;
pub use noise::{apply_gain_db, babble, gaussian_noise, mean_power, mix_at_snr, snr_db};
pub use resample::change_speed;
pub use room::{convolve, room_response, schroeder_rt60};
pub use stretch::change_tempo;

/// Resamples then stretches back so the duration is kept: pitch and formants move by `cents`
/// (100 cents = one semitone), as sox's `pitch` effect does. The output has the input's length.
pub fn shift_pitch(samples: &[f32], sample_rate: u32, cents: f64) -> Vec<f32> {
    let factor = 2f64.powf(cents / 1200.0);
    let faster = change_speed(samples, factor);
    let mut out = change_tempo(&faster, sample_rate, 1.0 / factor);
    out.resize(samples.len(), 0.0);
    out
}

/// A generator seeded by `seed` and a name (a clip id, a copy number), so that every item draws
/// the same numbers whatever the order or the thread it is processed in.
pub fn seeded_rng(seed: u64, name: &str) -> rand_pcg::Pcg64 {
    use rand::SeedableRng;
    let mut hasher = crc32fast::Hasher::new();
    hasher.update(name.as_bytes());
    let key = u64::from(hasher.finalize());
    // SplitMix64 finaliser: nearby seeds and keys give unrelated streams.
    let mut z = seed ^ key.rotate_left(32) ^ 0x9e37_79b9_7f4a_7c15;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    rand_pcg::Pcg64::seed_from_u64(z ^ (z >> 31))
}
