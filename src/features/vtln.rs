//! Vocal-tract-length normalisation (VTLN): a piecewise-linear warp of the frequency axis in
//! front of the mel filter bank, so that a speaker whose formants sit at `s` times the training
//! speaker's reaches the filter bank with them where the training speaker had them.
//!
//! The warp factor `alpha` multiplies the input's frequencies (`f' = alpha f`) up to a knee, and
//! a second linear piece then joins the knee to the filter bank's upper edge, which stays fixed
//! (Lee and Rose's warp with HTK's upper boundary): the bank keeps covering exactly the band it
//! covers unwarped, and no band falls off the top or reads past it. A voice with formants at
//! `s` times the model's is normalised by `alpha` near `1 / s`. `alpha = 1` is the identity, so
//! the unwarped features are exactly those of the front end without VTLN.
//!
//! Only the filter bank's triangles (and the pre-emphasis gain, which belongs to the warped
//! axis) see the warp; the log energy and so the voicing do not, which keeps every candidate
//! warp's frames voiced alike and their scores comparable.

use super::error::FeatureError;

/// The knee of the warp on the warped axis, as a fraction of the filter bank's upper edge, for
/// `alpha <= 1`; for `alpha > 1` the knee's input frequency is this fraction divided by `alpha`,
/// so the warped knee never passes the edge.
pub const WARP_KNEE_FRACTION: f64 = 0.85;

/// Smallest warp factor the front end takes.
pub const MIN_WARP: f32 = 0.5;
/// Largest warp factor the front end takes.
pub const MAX_WARP: f32 = 2.0;

/// The warped frequency of `hz` for the factor `alpha`, the filter bank's upper edge `high_hz`
/// staying where it is. Exactly `hz` for `alpha = 1`.
pub fn warp_hz(hz: f64, alpha: f64, high_hz: f64) -> f64 {
    if alpha == 1.0 {
        return hz;
    }
    let knee_out = WARP_KNEE_FRACTION * high_hz * alpha.min(1.0);
    let knee_in = knee_out / alpha;
    if hz <= knee_in {
        alpha * hz
    } else {
        knee_out + (hz - knee_in) * (high_hz - knee_out) / (high_hz - knee_in)
    }
}

/// Checks one warp factor: finite and within [`MIN_WARP`]..=[`MAX_WARP`].
pub fn check_warp(alpha: f32) -> Result<(), FeatureError> {
    if alpha.is_finite() && (MIN_WARP..=MAX_WARP).contains(&alpha) {
        Ok(())
    } else {
        Err(FeatureError::InvalidConfig {
            field: "warp",
            reason: format!("is {alpha}, must lie in {MIN_WARP}..={MAX_WARP}"),
        })
    }
}

/// `count` warp factors from `1 / max` to `max`, evenly spaced on a log scale (so symmetric about
/// 1, which is among them when `count` is odd: exactly 1.0). `count` 1 gives `[1.0]`.
pub fn warp_grid(max: f32, count: usize) -> Vec<f32> {
    if count <= 1 {
        return vec![1.0];
    }
    let half = (count - 1) as f64 / 2.0;
    let step = libm::log(f64::from(max)) / half;
    (0..count)
        .map(|i| libm::exp((i as f64 - half) * step) as f32)
        .collect()
}

/// The default search grid: 11 factors from 0.8 to 1.25.
pub fn default_warp_grid() -> Vec<f32> {
    warp_grid(1.25, 11)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warp_is_monotone_continuous_and_keeps_the_edges() {
        for alpha in [0.8, 0.9, 1.1, 1.25] {
            let high = 8000.0;
            assert_eq!(warp_hz(0.0, alpha, high), 0.0);
            assert!((warp_hz(high, alpha, high) - high).abs() < 1e-9);
            assert!((warp_hz(1000.0, alpha, high) - 1000.0 * alpha).abs() < 1e-9);
            let mut last = -1.0;
            for k in 0..=800 {
                let w = warp_hz(k as f64 * 10.0, alpha, high);
                assert!(w > last, "alpha {alpha} at {} Hz", k * 10);
                last = w;
            }
        }
        assert_eq!(warp_hz(1234.5, 1.0, 8000.0), 1234.5);
    }

    #[test]
    fn grid_is_symmetric_on_a_log_scale_and_holds_one() {
        let g = default_warp_grid();
        assert_eq!(g.len(), 11);
        assert_eq!(g[5], 1.0);
        assert!((g[0] - 0.8).abs() < 1e-6 && (g[10] - 1.25).abs() < 1e-6);
        for i in 0..5 {
            assert!((g[i] * g[10 - i] - 1.0).abs() < 1e-6);
        }
        assert_eq!(warp_grid(1.25, 1), vec![1.0]);
    }

    #[test]
    fn bad_warps_are_refused_by_name() {
        assert!(check_warp(1.1).is_ok());
        for bad in [0.0, -1.0, 3.0, f32::NAN, f32::INFINITY] {
            let e = check_warp(bad).unwrap_err().to_string();
            assert!(e.contains("warp"), "{e}");
        }
    }
}
