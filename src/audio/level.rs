//! Streaming RMS level of every 10 ms of input.
//!
//! Frame `k` covers the input samples `[b(k), b(k + 1))` with `b(k) = round(k * rate / 100)`, so
//! frames stay locked to the 10 ms grid of the acoustic features at any sample rate: at 48 kHz
//! every frame holds 480 samples, at 22.05 kHz they alternate between 221 and 220 samples and
//! never drift. The meter accepts blocks of any size (an AudioWorklet delivers 128 samples) and
//! allocates nothing while streaming.

use thiserror::Error;

/// Level frames per second (one every 10 ms).
pub const LEVEL_FRAMES_PER_SECOND: u32 = 100;

/// Why a meter could not be built.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum LevelError {
    /// The sample rate cannot hold one sample per 10 ms frame.
    #[error("sample rate {0} Hz is too low for 10 ms level frames (need at least 100 Hz)")]
    SampleRateTooLow(u32),
}

/// Streaming 10 ms RMS meter.
#[derive(Debug, Clone)]
pub struct RmsMeter {
    sample_rate: u32,
    /// Index of the frame being accumulated.
    frame: u64,
    /// Samples consumed since the start of the stream.
    consumed: u64,
    /// Stream position at which the current frame ends.
    frame_end: u64,
    /// Sum of squares of the current frame; f64 keeps 480 squared samples exact enough that
    /// block boundaries never change the result.
    sum_sq: f64,
    samples_in_frame: u32,
}

impl RmsMeter {
    /// A meter for input at `sample_rate` Hz.
    pub fn new(sample_rate: u32) -> Result<Self, LevelError> {
        if sample_rate < LEVEL_FRAMES_PER_SECOND {
            return Err(LevelError::SampleRateTooLow(sample_rate));
        }
        Ok(Self {
            sample_rate,
            frame: 0,
            consumed: 0,
            frame_end: frame_boundary(1, sample_rate),
            sum_sq: 0.0,
            samples_in_frame: 0,
        })
    }

    /// Sample rate in Hz.
    pub fn sample_rate(&self) -> u32 {
        self.sample_rate
    }

    /// Number of complete frames emitted so far.
    pub fn frames_emitted(&self) -> u64 {
        self.frame
    }

    /// The most samples any frame holds at this rate (`ceil(rate / 100)`).
    pub fn max_frame_len(&self) -> usize {
        self.sample_rate.div_ceil(LEVEL_FRAMES_PER_SECOND) as usize
    }

    /// The most frames that one block of `block_len` samples can complete.
    pub fn max_frames_per_block(&self, block_len: usize) -> usize {
        let min_frame_len = (self.sample_rate / LEVEL_FRAMES_PER_SECOND) as usize;
        block_len / min_frame_len + 1
    }

    /// Forgets the stream: the next sample starts frame 0 again.
    pub fn reset(&mut self) {
        *self = Self {
            sample_rate: self.sample_rate,
            frame: 0,
            consumed: 0,
            frame_end: frame_boundary(1, self.sample_rate),
            sum_sq: 0.0,
            samples_in_frame: 0,
        };
    }

    /// Feeds a block of samples; calls `emit` with the RMS of every frame the block completes,
    /// in order. A trailing partial frame is kept for the next block.
    pub fn push(&mut self, samples: &[f32], mut emit: impl FnMut(f32)) {
        let mut rest = samples;
        while !rest.is_empty() {
            let room = self.frame_end - self.consumed;
            let take = rest.len().min(usize::try_from(room).unwrap_or(usize::MAX));
            let (chunk, tail) = rest.split_at(take);
            for &s in chunk {
                let s = f64::from(s);
                self.sum_sq += s * s;
            }
            self.samples_in_frame += take as u32;
            self.consumed += take as u64;
            rest = tail;
            if self.consumed == self.frame_end {
                emit(self.finish_frame());
            }
        }
    }

    fn finish_frame(&mut self) -> f32 {
        let mean = self.sum_sq / f64::from(self.samples_in_frame.max(1));
        self.frame += 1;
        self.frame_end = frame_boundary(self.frame + 1, self.sample_rate);
        self.sum_sq = 0.0;
        self.samples_in_frame = 0;
        // sqrt is correctly rounded by IEEE 754 everywhere, so native and wasm agree bit for bit.
        mean.sqrt() as f32
    }
}

/// First sample of frame `k`: `round(k * rate / 100)`, halves rounded up.
fn frame_boundary(k: u64, sample_rate: u32) -> u64 {
    let fps = u64::from(LEVEL_FRAMES_PER_SECOND);
    (k * u64::from(sample_rate) + fps / 2) / fps
}

/// The 10 ms RMS track of a whole signal (complete frames only).
pub fn rms_track(samples: &[f32], sample_rate: u32) -> Result<Vec<f32>, LevelError> {
    let mut meter = RmsMeter::new(sample_rate)?;
    let mut levels = Vec::with_capacity(samples.len() / meter.max_frame_len() + 1);
    meter.push(samples, |rms| levels.push(rms));
    Ok(levels)
}

/// Converts an RMS amplitude to decibels relative to full scale, floored at `floor_db`.
pub fn rms_to_dbfs(rms: f32, floor_db: f32) -> f32 {
    if rms <= 0.0 {
        return floor_db;
    }
    (20.0 * libm::log10f(rms)).max(floor_db)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(freq: f32, amp: f32, rate: u32, len: usize) -> Vec<f32> {
        (0..len)
            .map(|n| amp * libm::sinf(2.0 * std::f32::consts::PI * freq * n as f32 / rate as f32))
            .collect()
    }

    #[test]
    fn sine_level_is_amplitude_over_root_two() {
        // 1 kHz fits exactly 10 periods into 10 ms, so each frame's RMS is exact.
        let levels = rms_track(&sine(1000.0, 0.5, 48_000, 48_000), 48_000).unwrap();
        assert_eq!(levels.len(), 100);
        for rms in levels {
            assert!((rms - 0.5 / 2f32.sqrt()).abs() < 1e-4, "rms {rms}");
        }
    }

    #[test]
    fn block_size_does_not_change_levels() {
        let signal = sine(440.0, 0.3, 44_100, 44_100 + 77);
        let whole = rms_track(&signal, 44_100).unwrap();
        for block in [1, 7, 128, 441, 1000] {
            let mut meter = RmsMeter::new(44_100).unwrap();
            let mut levels = Vec::new();
            for chunk in signal.chunks(block) {
                meter.push(chunk, |rms| levels.push(rms));
            }
            assert_eq!(levels, whole, "block size {block}");
        }
    }

    #[test]
    fn frames_follow_the_rounded_ten_ms_grid() {
        // At 22.05 kHz frames alternate 220/221 samples (220.5 on average) and never drift.
        let mut meter = RmsMeter::new(22_050).unwrap();
        let mut count = 0;
        meter.push(&vec![0.1; 22_050 * 3], |_| count += 1);
        assert_eq!(count, 300);
        assert_eq!(frame_boundary(1, 22_050), 221);
        assert_eq!(frame_boundary(2, 22_050), 441);
        assert_eq!(frame_boundary(100, 22_050), 22_050);
    }

    #[test]
    fn level_follows_loudness_changes_within_one_frame() {
        let rate = 48_000;
        let mut signal = vec![0.0f32; 4800];
        signal.extend(sine(1000.0, 0.8, rate, 4800));
        let levels = rms_track(&signal, rate).unwrap();
        assert!(levels[..10].iter().all(|&l| l == 0.0));
        assert!(levels[10..].iter().all(|&l| l > 0.5));
    }

    #[test]
    fn low_sample_rate_is_rejected() {
        assert_eq!(
            RmsMeter::new(50).unwrap_err(),
            LevelError::SampleRateTooLow(50)
        );
    }

    #[test]
    fn reset_restarts_the_frame_grid() {
        let mut meter = RmsMeter::new(48_000).unwrap();
        meter.push(&[0.5; 300], |_| {});
        meter.reset();
        let mut levels = Vec::new();
        meter.push(&[0.25; 480], |rms| levels.push(rms));
        assert_eq!(levels, vec![0.25]);
        assert_eq!(meter.frames_emitted(), 1);
    }

    #[test]
    fn max_frames_per_block_bounds_the_output() {
        for rate in [8_000, 22_050, 44_100, 48_000, 96_000] {
            let mut meter = RmsMeter::new(rate).unwrap();
            let bound = meter.max_frames_per_block(128);
            for _ in 0..2000 {
                let mut n = 0;
                meter.push(&[0.1; 128], |_| n += 1);
                assert!(n <= bound, "rate {rate}: {n} > {bound}");
            }
        }
    }

    #[test]
    fn dbfs_of_full_scale_and_silence() {
        assert!((rms_to_dbfs(1.0, -100.0)).abs() < 1e-6);
        assert!((rms_to_dbfs(0.1, -100.0) + 20.0).abs() < 1e-4);
        assert_eq!(rms_to_dbfs(0.0, -90.0), -90.0);
    }
}
