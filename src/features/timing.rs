//! Where each acoustic frame sits in the input.
//!
//! Frame `k` is centred at `(k + 0.5) * frame_ms` (5, 15, 25 ... ms with the default 10 ms step).
//! The centre is rounded to the nearest sample from the exact time, never accumulated from a
//! rounded hop, so non-integer hops (220.5 samples at 22.05 kHz) never drift.

use super::config::FrontEndConfig;

/// Frame placement for one sample rate.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTiming {
    sample_rate: f64,
    frame_ms: f64,
    window_len: usize,
}

impl FrameTiming {
    /// Placement for `sample_rate` and the frame step and window length of `cfg`.
    pub fn new(sample_rate: u32, cfg: &FrontEndConfig) -> Self {
        let rate = f64::from(sample_rate);
        let window = libm::floor(f64::from(cfg.window_ms) * rate / 1000.0 + 0.5);
        Self {
            sample_rate: rate,
            frame_ms: f64::from(cfg.frame_ms),
            window_len: (window as usize).max(2),
        }
    }

    /// Window length in samples: `window_ms` rounded to the nearest sample.
    pub fn window_len(&self) -> usize {
        self.window_len
    }

    /// The sample nearest to the centre of frame `k`.
    pub fn centre_sample(&self, k: u64) -> i64 {
        let exact = (2.0 * k as f64 + 1.0) * self.frame_ms * self.sample_rate / 2000.0;
        libm::floor(exact + 0.5) as i64
    }

    /// First sample of frame `k`'s window (negative near the start: zero padding).
    pub fn window_start(&self, k: u64) -> i64 {
        self.centre_sample(k) - (self.window_len / 2) as i64
    }

    /// One past the last sample of frame `k`'s window.
    pub fn window_end(&self, k: u64) -> i64 {
        self.window_start(k) + self.window_len as i64
    }

    /// Number of frames whose centre lies inside an input of `num_samples` samples.
    pub fn frame_count(&self, num_samples: u64) -> u64 {
        let n = num_samples as i64;
        let per_frame = self.frame_ms * self.sample_rate / 1000.0;
        let mut k = libm::floor(num_samples as f64 / per_frame) as u64;
        while self.centre_sample(k) < n {
            k += 1;
        }
        while k > 0 && self.centre_sample(k - 1) >= n {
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
    fn centres_follow_exact_time_at_non_integer_hop() {
        let t = FrameTiming::new(22_050, &FrontEndConfig::default());
        assert_eq!(t.window_len(), 551);
        // 5 ms = 110.25 samples, 15 ms = 330.75 samples.
        assert_eq!(t.centre_sample(0), 110);
        assert_eq!(t.centre_sample(1), 331);
        // After an hour the centre is still the rounded exact time.
        let k = 360_000;
        assert_eq!(t.centre_sample(k), (k as i64 * 2205 + 1103) / 10);
    }

    #[test]
    fn frame_count_counts_centres_inside_input() {
        let t = FrameTiming::new(16_000, &FrontEndConfig::default());
        assert_eq!(t.frame_count(0), 0);
        assert_eq!(t.frame_count(80), 0);
        assert_eq!(t.frame_count(81), 1);
        assert_eq!(t.frame_count(16_000), 100);
        assert_eq!(t.frame_count(16_081), 101);
    }
}
