//! The 10 ms RMS meter compiled to wasm and run in headless Chromium, used the way the
//! AudioWorklet uses it: samples written through a `Float32Array` view of wasm memory.
#![cfg(target_arch = "wasm32")]

use js_sys::{Float32Array, WebAssembly};
use lipsync_hmm::audio::level::{rms_track, RmsMeter};
use lipsync_hmm::wasm::{LevelMeter, LEVEL_INPUT_CAPACITY};
use wasm_bindgen::JsCast;
use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const QUANTUM: usize = 128;

/// A 1 kHz sine (whole periods in every 10 ms frame) at `amp`, `len` samples at 48 kHz.
fn sine_48k(amp: f32, len: usize) -> Vec<f32> {
    (0..len)
        .map(|n| amp * libm::sinf(2.0 * core::f32::consts::PI * 1000.0 * n as f32 / 48_000.0))
        .collect()
}

/// Writes `block` into the meter's input buffer the way the worklet does.
fn write_through_memory_view(meter: &mut LevelMeter, block: &[f32]) {
    let memory: WebAssembly::Memory = wasm_bindgen::memory().unchecked_into();
    let view = Float32Array::new_with_byte_offset_and_length(
        &memory.buffer(),
        meter.input_ptr() as u32,
        meter.input_capacity() as u32,
    );
    view.subarray(0, block.len() as u32).copy_from(block);
}

/// Current size of wasm memory in bytes.
fn memory_bytes() -> u32 {
    let memory: WebAssembly::Memory = wasm_bindgen::memory().unchecked_into();
    memory
        .buffer()
        .unchecked_into::<js_sys::ArrayBuffer>()
        .byte_length()
}

/// Feeds `signal` in quanta through the JS-facing API; returns every level and the wasm memory
/// size in bytes before and after.
fn run_through_adapter(signal: &[f32], rate: u32) -> (Vec<f32>, u32, u32) {
    let mut meter = LevelMeter::new(rate).unwrap();
    let mut levels = Vec::with_capacity(signal.len() / 400 + 1);
    let before = memory_bytes();
    for quantum in signal.chunks(QUANTUM) {
        write_through_memory_view(&mut meter, quantum);
        let n = meter.process(quantum.len());
        for i in 0..n {
            levels.push(meter.level(i).unwrap());
        }
    }
    let after = memory_bytes();
    (levels, before, after)
}

#[wasm_bindgen_test]
fn sine_through_memory_view_gives_amplitude_over_root_two() {
    let (levels, _, _) = run_through_adapter(&sine_48k(0.5, 48_000), 48_000);
    assert_eq!(levels.len(), 100);
    for rms in levels {
        assert!(
            (rms - 0.5 / core::f32::consts::SQRT_2).abs() < 1e-4,
            "rms {rms}"
        );
    }
}

#[wasm_bindgen_test]
fn adapter_matches_the_batch_track_exactly() {
    // Speech-like envelope: silence, a loud burst, a quiet burst, silence.
    let mut signal = vec![0.0f32; 9_600];
    signal.extend(sine_48k(0.8, 14_400));
    signal.extend(sine_48k(0.05, 19_200));
    signal.extend(vec![0.0f32; 4_800 + 77]);
    let (levels, _, _) = run_through_adapter(&signal, 48_000);
    assert_eq!(levels, rms_track(&signal, 48_000).unwrap());
    assert!(levels[..20].iter().all(|&l| l == 0.0));
    assert!(levels[21..49].iter().all(|&l| l > 0.5));
    assert!(levels[51..89].iter().all(|&l| l > 0.03 && l < 0.04));
}

#[wasm_bindgen_test]
fn streaming_allocates_nothing_so_memory_views_stay_valid() {
    let (levels, before, after) = run_through_adapter(&sine_48k(0.3, 10 * 48_000), 48_000);
    assert_eq!(levels.len(), 1000);
    assert_eq!(before, after, "wasm memory grew while streaming");
}

#[wasm_bindgen_test]
fn cd_rate_frames_hold_441_samples() {
    let mut meter = RmsMeter::new(44_100).unwrap();
    let mut count = 0;
    meter.push(&vec![0.25; 44_100 + 440], |rms| {
        assert!((rms - 0.25).abs() < 1e-6);
        count += 1;
    });
    assert_eq!(count, 100);
}

#[wasm_bindgen_test]
fn an_oversized_block_is_clamped_and_a_low_rate_is_an_error_not_a_panic() {
    let mut meter = LevelMeter::new(48_000).unwrap();
    meter.process(LEVEL_INPUT_CAPACITY + 1);
    assert_eq!(meter.dropped(), 1);
    assert!(LevelMeter::new(10).is_err());
}
