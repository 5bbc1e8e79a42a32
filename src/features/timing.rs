//! Where each acoustic frame sits in the input.
//!
//! Frame `k` is centred at exactly `(k + 0.5) * frame_ms` (5, 15, 25 ... ms with the default
//! 10 ms step). The centre is computed from the frame number each time, never accumulated from
//! a rounded hop, and the Hamming window is evaluated at the exact times of the samples around
//! it, so a non-integer hop (220.5 samples at 22.05 kHz) neither drifts nor jitters, and frames
//! at different rates see the same stretch of sound.

use super::config::FrontEndConfig;

/// Frame placement for one sample rate.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTiming {
    step: f64,
    half_width: f64,
    reach: i64,
    buffer_len: usize,
}

impl FrameTiming {
    /// Placement for `sample_rate` and the frame step and window length of `cfg`.
    pub fn new(sample_rate: u32, cfg: &FrontEndConfig) -> Self {
        let rate = f64::from(sample_rate);
        let half_width = f64::from(cfg.window_ms) * rate / 2000.0;
        let reach = libm::ceil(half_width) as i64;
        Self {
            step: f64::from(cfg.frame_ms) * rate / 1000.0,
            half_width,
            reach,
            buffer_len: 2 * reach as usize + 2,
        }
    }

    /// Half the window length, in samples (not rounded).
    pub fn half_width(&self) -> f64 {
        self.half_width
    }

    /// Samples in the buffer that holds one window: every sample within half a window of the
    /// centre, whatever the centre's fractional position.
    pub fn buffer_len(&self) -> usize {
        self.buffer_len
    }

    /// Exact centre of frame `k`, in samples from the start of the input.
    pub fn centre(&self, k: u64) -> f64 {
        (2.0 * k as f64 + 1.0) * self.step / 2.0
    }

    /// The sample nearest to the centre of frame `k`.
    pub fn centre_sample(&self, k: u64) -> i64 {
        libm::floor(self.centre(k) + 0.5) as i64
    }

    /// Fraction of a sample by which frame `k`'s centre lies after sample `floor(centre)`.
    pub fn phase(&self, k: u64) -> f64 {
        let c = self.centre(k);
        c - libm::floor(c)
    }

    /// First sample of frame `k`'s window buffer (negative near the start: zero padding).
    pub fn window_start(&self, k: u64) -> i64 {
        libm::floor(self.centre(k)) as i64 - self.reach
    }

    /// One past the last sample of frame `k`'s window buffer.
    pub fn window_end(&self, k: u64) -> i64 {
        self.window_start(k) + self.buffer_len as i64
    }

    /// Number of frames whose centre lies inside an input of `num_samples` samples.
    pub fn frame_count(&self, num_samples: u64) -> u64 {
        let n = num_samples as f64;
        let mut k = libm::floor(n / self.step) as u64;
        while self.centre(k) < n {
            k += 1;
        }
        while k > 0 && self.centre(k - 1) >= n {
            k -= 1;
        }
        k
    }
}

/// Number of frames the front end produces for `num_samples` samples at `sample_rate`.
pub fn frame_count(num_samples: usize, sample_rate: u32, cfg: &FrontEndConfig) -> usize {
    FrameTiming::new(sample_rate, cfg).frame_count(num_samples as u64) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centres_are_exact_at_non_integer_hop() {
        let t = FrameTiming::new(22_050, &FrontEndConfig::default());
        // 5 ms = 110.25 samples, 15 ms = 330.75 samples.
        assert_eq!(
            (t.centre(0), t.phase(0), t.centre_sample(0)),
            (110.25, 0.25, 110)
        );
        assert_eq!(
            (t.centre(1), t.phase(1), t.centre_sample(1)),
            (330.75, 0.75, 331)
        );
        assert_eq!(t.half_width(), 275.625);
        assert_eq!(t.window_start(1), 330 - 276);
        // After ten hours the centre is still exact: (2k + 1) * 110.25 samples.
        let k = 3_600_000;
        assert_eq!(t.centre(k), (2 * k + 1) as f64 * 110.25);
    }

    #[test]
    fn frame_count_counts_centres_inside_input() {
        let t = FrameTiming::new(16_000, &FrontEndConfig::default());
        assert_eq!(t.frame_count(0), 0);
        assert_eq!(t.frame_count(80), 0);
        assert_eq!(t.frame_count(81), 1);
        assert_eq!(t.frame_count(16_000), 100);
        assert_eq!(t.frame_count(16_081), 101);
        let t = FrameTiming::new(44_100, &FrontEndConfig::default());
        // Frame 0 is centred at 220.5 samples.
        assert_eq!((t.frame_count(220), t.frame_count(221)), (0, 1));
    }
}
