//! WebAssembly adapter: thin wasm-bindgen wrappers over the core modules for the web app.
//!
//! The AudioWorklet calls into these types for every 128-sample render quantum, so their hot
//! methods allocate nothing: each wrapper owns its input buffer, JavaScript writes samples into a
//! `Float32Array` view of wasm memory at [`LevelMeter::input_ptr`], then calls
//! [`LevelMeter::process`] with the number of samples written. Because nothing grows after
//! construction, wasm memory never grows and the JavaScript views stay valid.
//!
//! The module compiles natively too (wasm-bindgen generates inert stubs there), so native lints
//! and tests cover it; only the JavaScript error values need a real wasm host.

pub mod avatar;
pub mod engine;
pub mod features;
pub mod panic;

use wasm_bindgen::prelude::*;

use crate::audio::level::{RmsMeter, LEVEL_FRAMES_PER_SECOND};

/// The sample rates the engine takes, as `[min, max]` in Hz (live and offline alike), so
/// JavaScript can tell a device rate it must resample from a model error.
#[wasm_bindgen(js_name = sampleRateRange)]
pub fn sample_rate_range() -> Vec<u32> {
    vec![
        crate::features::MIN_SAMPLE_RATE,
        crate::features::MAX_SAMPLE_RATE,
    ]
}

/// Samples the input buffer of a [`LevelMeter`] holds: 32 render quanta, far more than one call
/// ever needs, so callers may batch blocks if they like.
pub const LEVEL_INPUT_CAPACITY: usize = 4096;

/// The part of a `len`-sample request an input buffer of `capacity` holds; a request beyond it
/// is counted in `dropped`, so audio-thread calls clamp instead of throwing.
pub(crate) fn clamp_to_buffer(len: usize, capacity: usize, dropped: &mut u32) -> usize {
    if len > capacity {
        *dropped = dropped.saturating_add(1);
        capacity
    } else {
        len
    }
}

/// The 10 ms levels of a stream, kept for JavaScript to read in bulk, and where the next level
/// ends: the part [`LevelMeter`] and [`engine::LiveSynth`] share.
pub(crate) struct StreamLevels {
    meter: RmsMeter,
    levels: Vec<f32>,
    /// Samples consumed since the start (or the last reset).
    consumed: u64,
}

impl StreamLevels {
    /// Levels for blocks of up to `max_block` samples; all buffers are allocated here.
    pub(crate) fn new(meter: RmsMeter, max_block: usize) -> Self {
        let levels = Vec::with_capacity(meter.max_frames_per_block(max_block));
        Self {
            meter,
            levels,
            consumed: 0,
        }
    }

    /// Meters `block` (at most `max_block` samples); returns the levels it completed, readable
    /// at [`ptr`](Self::ptr).
    pub(crate) fn push(&mut self, block: &[f32]) -> usize {
        self.levels.clear();
        let levels = &mut self.levels;
        // `levels` was sized for the largest block, so these pushes never reallocate.
        self.meter.push(block, |rms| levels.push(rms));
        self.consumed += block.len() as u64;
        self.levels.len()
    }

    /// Samples still missing before the next level is complete (at least 1). Level `k` ends at
    /// sample `round((k + 1) * rate / 100)`, halves rounded up, as [`RmsMeter`] frames it.
    pub(crate) fn samples_needed(&self) -> usize {
        let fps = u64::from(LEVEL_FRAMES_PER_SECOND);
        let end = ((self.meter.frames_emitted() + 1) * u64::from(self.meter.sample_rate())
            + fps / 2)
            / fps;
        end.saturating_sub(self.consumed).max(1) as usize
    }

    pub(crate) fn ptr(&self) -> *const f32 {
        self.levels.as_ptr()
    }

    pub(crate) fn completed(&self) -> &[f32] {
        &self.levels
    }

    pub(crate) fn meter(&self) -> &RmsMeter {
        &self.meter
    }

    pub(crate) fn reset(&mut self) {
        self.meter.reset();
        self.levels.clear();
        self.consumed = 0;
    }
}

/// Streaming 10 ms RMS meter for the AudioWorklet (see [`RmsMeter`]), for a page without a
/// model: with one, [`engine::LiveSynth`] meters the same input in the same call.
#[wasm_bindgen]
pub struct LevelMeter {
    levels: StreamLevels,
    input: Vec<f32>,
    dropped: u32,
    panic_armed: bool,
}

#[wasm_bindgen]
impl LevelMeter {
    /// A meter for input at `sample_rate` Hz; fails for rates below 100 Hz.
    #[wasm_bindgen(constructor)]
    pub fn new(sample_rate: u32) -> Result<LevelMeter, JsError> {
        let meter = RmsMeter::new(sample_rate).map_err(|e| JsError::new(&e.to_string()))?;
        Ok(Self::from_meter(meter))
    }

    /// Address (byte offset in wasm memory) of the input buffer of
    /// [`input_capacity`](Self::input_capacity) `f32` samples.
    pub fn input_ptr(&mut self) -> *mut f32 {
        self.input.as_mut_ptr()
    }

    /// Number of samples the input buffer holds.
    pub fn input_capacity(&self) -> usize {
        self.input.len()
    }

    /// Consumes the first `len` samples of the input buffer; returns how many new 10 ms levels
    /// they completed (read them with [`level`](Self::level)). A `len` beyond the buffer is
    /// clamped and counted in [`dropped`](Self::dropped): the audio thread never sees an
    /// exception, and a plain number costs no allocation per call (a `Result` would come back
    /// to JavaScript as a fresh array).
    pub fn process(&mut self, len: usize) -> usize {
        let len = clamp_to_buffer(len, self.input.len(), &mut self.dropped);
        self.process_block(len)
    }

    /// Calls whose `len` exceeded the input buffer (and were clamped) since the start.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// The `i`-th level completed by the last [`process`](Self::process) call, as linear RMS
    /// (full scale = 1); `undefined` when `i` is out of range.
    pub fn level(&self, i: usize) -> Option<f32> {
        self.levels.completed().get(i).copied()
    }

    /// Number of levels completed by the last [`process`](Self::process) call.
    pub fn level_count(&self) -> usize {
        self.levels.completed().len()
    }

    /// Address of the levels completed by the last call, for reading them in bulk. It never
    /// changes: the buffer is allocated once at its full size.
    pub fn levels_ptr(&self) -> *const f32 {
        self.levels.ptr()
    }

    /// Samples still missing before the next level is complete (at least 1): the worklet
    /// gathers that many in the input buffer and calls [`process`](Self::process) once, instead
    /// of once per render quantum, and gets each level at the quantum that completes it.
    pub fn samples_needed(&self) -> usize {
        self.levels.samples_needed()
    }

    /// Total 10 ms frames completed since the start (or the last [`reset`](Self::reset)).
    pub fn frames_emitted(&self) -> f64 {
        self.levels.meter().frames_emitted() as f64
    }

    /// Sample rate in Hz.
    pub fn sample_rate(&self) -> u32 {
        self.levels.meter().sample_rate()
    }

    /// Forgets the stream: the next sample starts frame 0.
    pub fn reset(&mut self) {
        self.levels.reset();
    }

    /// Test hook: the next [`process`](Self::process) call panics, as a bug in the engine would,
    /// so the recovery of the AudioWorklet and the page can be tested end to end. Only the
    /// worklet's `test-panic` message calls it, and the worklet honours that message only when
    /// it was created with `testHooks: true` (docs/robustness.md).
    pub fn panic_on_next_process(&mut self) {
        self.panic_armed = true;
    }
}

impl LevelMeter {
    fn from_meter(meter: RmsMeter) -> Self {
        Self {
            levels: StreamLevels::new(meter, LEVEL_INPUT_CAPACITY),
            input: vec![0.0; LEVEL_INPUT_CAPACITY],
            dropped: 0,
            panic_armed: false,
        }
    }

    /// The allocation-free core of [`process`](Self::process), on a `len` within the buffer.
    fn process_block(&mut self, len: usize) -> usize {
        if std::mem::take(&mut self.panic_armed) {
            panic!("LevelMeter.process: panic requested by the test hook");
        }
        self.levels.push(&self.input[..len])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quanta_written_to_the_input_buffer_yield_levels() {
        let mut meter = LevelMeter::from_meter(RmsMeter::new(48_000).unwrap());
        let capacity_before = meter.levels.levels.capacity();
        let mut total = 0;
        for _ in 0..375 {
            meter.input[..128].fill(0.5);
            total += meter.process(128);
            for i in 0..meter.level_count() {
                assert!((meter.level(i).unwrap() - 0.5).abs() < 1e-6);
            }
        }
        // 375 quanta of 128 samples are exactly one second: 100 frames.
        assert_eq!(total, 100);
        assert_eq!(meter.frames_emitted(), 100.0);
        assert_eq!(meter.levels.levels.capacity(), capacity_before);
    }

    #[test]
    fn samples_needed_says_when_the_next_level_completes() {
        // 22.05 kHz frames alternate between 221 and 220 samples; 44.1 kHz is the odd rate of
        // the demo. One sample at a time: a level appears exactly when the meter said it would.
        for rate in [22_050, 44_100, 48_000] {
            let mut meter = LevelMeter::from_meter(RmsMeter::new(rate).expect("a supported rate"));
            let mut levels = 0;
            for n in 0..rate as usize {
                let needed = meter.samples_needed();
                meter.input[0] = (n % 7) as f32 * 0.1;
                let completed = meter.process(1);
                assert_eq!(completed == 1, needed == 1, "{rate} Hz, sample {n}");
                levels += completed;
            }
            assert_eq!(levels, 100, "{rate} Hz");
        }
    }

    #[test]
    fn the_test_hook_panics_once() {
        let _serial = panic::PANICKING_TESTS
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let mut meter = LevelMeter::from_meter(RmsMeter::new(48_000).unwrap());
        meter.panic_on_next_process();
        let caught =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| meter.process_block(128)));
        let message = caught.expect_err("the armed call panics");
        assert_eq!(
            message.downcast_ref::<&str>().copied(),
            Some("LevelMeter.process: panic requested by the test hook")
        );
        assert_eq!(meter.process(128), 0);
    }

    #[test]
    fn an_oversized_block_is_clamped_and_counted() {
        let mut meter = LevelMeter::from_meter(RmsMeter::new(48_000).unwrap());
        meter.input.fill(0.25);
        // The whole buffer is metered (4096 samples at 48 kHz hold 8 complete 10 ms frames).
        assert_eq!(meter.process(LEVEL_INPUT_CAPACITY + 1), 8);
        assert_eq!(meter.dropped(), 1);
        assert!((meter.level(0).unwrap() - 0.25).abs() < 1e-6);
        assert_eq!(meter.process(128), 0);
        assert_eq!(meter.dropped(), 1);
    }
}
