//! The live engine's constructor compiled to wasm and run in headless Chromium: the errors
//! JavaScript sees for bad calibration arguments, and the waiting calibration's switch.
#![cfg(target_arch = "wasm32")]

use js_sys::{Error, RangeError};
use lipsync_hmm::wasm::engine::LiveSynth;
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_test::{wasm_bindgen_test, wasm_bindgen_test_configure};

wasm_bindgen_test_configure!(run_in_browser);

const MODEL: &[u8] = include_bytes!("../models/default.lsm");
const RATE: u32 = 48_000;

fn error_of(result: Result<LiveSynth, JsValue>) -> JsValue {
    match result {
        Ok(_) => panic!("the constructor accepted bad arguments"),
        Err(e) => e,
    }
}

fn message(e: &JsValue) -> String {
    e.dyn_ref::<Error>()
        .map(|e| String::from(e.message()))
        .expect("an Error")
}

#[wasm_bindgen_test]
fn bad_calibration_arguments_throw_a_range_error_naming_them() {
    for seconds in [f32::NAN, -1.0, 0.05, 601.0] {
        for wait in [None, Some(false), Some(true)] {
            let e = error_of(LiveSynth::new(MODEL, RATE, seconds, true, wait));
            assert!(e.is_instance_of::<RangeError>(), "{seconds} s: {e:?}");
            assert!(message(&e).contains("calibrate_seconds"), "{}", message(&e));
        }
    }
    let e = error_of(LiveSynth::new(MODEL, RATE, 0.0, true, Some(true)));
    assert!(e.is_instance_of::<RangeError>());
    assert!(
        message(&e).contains("wait_for_calibration"),
        "{}",
        message(&e)
    );
    // A bad model stays a plain Error.
    let e = error_of(LiveSynth::new(b"not a model", RATE, 3.0, true, Some(true)));
    assert!(!e.is_instance_of::<RangeError>());
    assert!(message(&e).contains("model"), "{}", message(&e));
}

#[wasm_bindgen_test]
fn the_waiting_calibration_is_switched_by_the_fifth_argument() {
    let waiting = LiveSynth::new(MODEL, RATE, 3.0, true, Some(true)).expect("waiting");
    assert!(waiting.waits_for_calibration());
    assert_eq!(waiting.calibration_progress(), 0.0);
    for wait in [None, Some(false)] {
        let moving = LiveSynth::new(MODEL, RATE, 3.0, true, wait).expect("calibrating");
        assert!(!moving.waits_for_calibration());
    }
    let adaptive = LiveSynth::new(MODEL, RATE, 0.0, true, None).expect("adaptive");
    assert!(!adaptive.waits_for_calibration());
    assert_eq!(adaptive.calibration_progress(), 1.0);
}

#[wasm_bindgen_test]
fn the_engine_meters_its_input_in_the_same_call_and_says_when_its_next_frame_is_due() {
    use lipsync_hmm::audio::level::rms_track;
    let mut live = LiveSynth::new(MODEL, RATE, 0.0, true, None).expect("adaptive");
    let signal: Vec<f32> = (0..RATE as usize)
        .map(|n| 0.3 * libm::sinf(n as f32 * 0.05) * (1.0 + (n / 4800 % 2) as f32))
        .collect();
    let memory: js_sys::WebAssembly::Memory = wasm_bindgen::memory().unchecked_into();
    let (mut levels, mut faces, mut calls) = (Vec::new(), 0, 0);
    let mut pending = 0usize;
    for quantum in signal.chunks(128) {
        let view = js_sys::Float32Array::new_with_byte_offset_and_length(
            &memory.buffer(),
            live.input_ptr() as u32,
            live.input_capacity() as u32,
        );
        view.subarray(pending as u32, (pending + quantum.len()) as u32)
            .copy_from(quantum);
        pending += quantum.len();
        if pending < live.samples_needed() {
            continue;
        }
        faces += live.process(pending);
        calls += 1;
        pending = 0;
        let out = js_sys::Float32Array::new_with_byte_offset_and_length(
            &memory.buffer(),
            live.levels_ptr() as u32,
            live.level_count() as u32,
        );
        levels.extend(out.to_vec());
    }
    // One call per 10 ms frame, every face of the second, the meter's own levels bit for bit
    // (the last, incomplete frame's level waits for the next call).
    assert!(calls <= 101, "{calls} calls");
    assert!(faces >= 90, "{faces} faces");
    let reference = rms_track(&signal, RATE).expect("48 kHz");
    assert!(
        levels.len() + 1 >= reference.len(),
        "{} levels",
        levels.len()
    );
    assert_eq!(levels[..], reference[..levels.len()]);
}
