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
