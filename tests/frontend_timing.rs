//! Frame timing: frame k is centred at (10k + 5) ms at every rate, with no drift.
#![cfg(not(target_arch = "wasm32"))]

use lipsync_hmm::features::{frame_count, raw_frames, FrontEndConfig};

/// Index of the frame with the most energy among frames `around - 3 ..= around + 3`.
fn loudest_near(energies: &[f32], around: usize) -> usize {
    (around.saturating_sub(3)..=around + 3)
        .max_by(|&a, &b| energies[a].total_cmp(&energies[b]))
        .unwrap_or(around)
}

#[test]
fn clicks_land_in_the_frame_centred_nearest_to_them() {
    let cfg = FrontEndConfig::default();
    let seconds = 30.0;
    // Click times chosen 0.3 ms off a frame centre, near the start, in the middle, near the end.
    let clicks = [0.0253, 0.7047, 1.2153, 13.3347, 29.3853];
    for rate in [8_000, 11_025, 16_000, 22_050, 44_100, 48_000] {
        let len = (seconds * rate as f64) as usize;
        let mut samples = vec![0.0f32; len];
        for &t in &clicks {
            samples[(t * rate as f64).round() as usize] = 0.5;
        }
        let raw = raw_frames(&samples, rate, &cfg).expect("analysis");
        assert_eq!(raw.len(), 3000);
        assert_eq!(frame_count(len, rate, &cfg), 3000);
        let energies: Vec<f32> = raw.iter().map(|f| f[0]).collect();
        for &t in &clicks {
            let expected = ((t * 1000.0 - 5.0) / 10.0).round() as usize;
            assert_eq!(
                loudest_near(&energies, expected),
                expected,
                "{rate} Hz, click at {t} s"
            );
        }
    }
}
