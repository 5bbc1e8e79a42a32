//! Soak: long audio through the live path (`RealtimeSynth`, 128-sample quanta at 48 kHz).
//! Memory stays flat (not one allocation after construction), faces keep coming at 25 per second
//! and their delay behind the audio clock does not drift.
//!
//! The normal test run soaks 60 s of audio. The hour runs with
//! `cargo test --release --test soak_streaming -- --ignored --nocapture`; `LIPSYNC_MODEL` picks
//! a trained model (default: the small synthetic one), `SOAK_SECONDS` the length and
//! `SOAK_JSON` a file for the numbers (`npm run bench` uses these).
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

mod robustness_support;

use std::time::Instant;

use lipsync_hmm::decoding::RealtimeOptions;
use lipsync_hmm::decoding::{realtime, FaceFrame, RealtimeSynth};
use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::model::{from_bytes, Model};
use robustness_support::tiny_model;

const RATE: u32 = 48_000;
const QUANTUM: usize = 128;
/// Distinct stretches of audio cycled through the soak (count, seconds each), so it is not one
/// short loop; the minute in the normal test run uses fewer, as generating them costs more than
/// the soak itself.
const LONG_STRETCHES: (u64, f32) = (4, 30.0);
const SHORT_STRETCHES: (u64, f32) = (1, 5.0);

/// Resident memory of this process in KiB (Linux), if known.
fn rss_kib() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4)
}

fn soak_model() -> (Model, String) {
    match std::env::var("LIPSYNC_MODEL") {
        Ok(path) => {
            let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
            (
                from_bytes(&bytes).unwrap_or_else(|e| panic!("{path}: {e}")),
                path,
            )
        }
        Err(_) => (tiny_model(), "small synthetic model".into()),
    }
}

struct SoakResult {
    faces: u64,
    expected_faces: u64,
    allocations: u64,
    lag_min_ms: f64,
    lag_max_ms: f64,
    rss_kib: Vec<u64>,
    cpu_seconds: f64,
}

fn soak(model: Model, seconds: u64, (stretches, stretch_seconds): (u64, f32)) -> SoakResult {
    let audio: Vec<Vec<f32>> = (0..stretches)
        .map(|s| speech_like(RATE, stretch_seconds, 500 + s))
        .collect();
    let mut synth = RealtimeSynth::new(
        model,
        RATE,
        realtime::adaptive(),
        RealtimeOptions::default(),
    )
    .expect("synth");
    let total_samples = seconds * u64::from(RATE);
    let mut written: u64 = 0;
    let mut faces: u64 = 0;
    let mut next_index_ok = true;
    let (mut lag_min, mut lag_max) = (f64::MAX, f64::MIN);
    let mut rss = Vec::with_capacity(64);
    rss.extend(rss_kib());
    let rss_every = 600 * u64::from(RATE);
    let started = Instant::now();
    counting_alloc::set_counting(true);
    'outer: for stretch in audio.iter().cycle() {
        for block in stretch.chunks(QUANTUM) {
            if written >= total_samples {
                break 'outer;
            }
            written += block.len() as u64;
            let now_s = written as f64 / f64::from(RATE);
            synth.push(block, &mut |f: &FaceFrame| {
                next_index_ok &= f.index == faces;
                faces += 1;
                // Face j covers [40j, 40j + 40) ms of audio; how long after its end it came out.
                let lag = now_s - (f.index + 1) as f64 * 0.04;
                lag_min = lag_min.min(lag);
                lag_max = lag_max.max(lag);
            });
            if written % rss_every < block.len() as u64 {
                counting_alloc::set_counting(false);
                rss.extend(rss_kib());
                counting_alloc::set_counting(true);
            }
        }
    }
    counting_alloc::set_counting(false);
    let cpu_seconds = started.elapsed().as_secs_f64();
    rss.extend(rss_kib());
    assert!(next_index_ok, "face indices skipped or repeated");
    SoakResult {
        faces,
        expected_faces: seconds * 25,
        allocations: counting_alloc::allocations(),
        lag_min_ms: lag_min * 1000.0,
        lag_max_ms: lag_max * 1000.0,
        rss_kib: rss,
        cpu_seconds,
    }
}

fn check(result: &SoakResult) {
    assert_eq!(result.allocations, 0, "allocations while streaming");
    // The last faces wait for their lookahead: at most two faces short of 25 per second.
    assert!(
        result.faces <= result.expected_faces && result.faces + 2 >= result.expected_faces,
        "{} faces for {} expected",
        result.faces,
        result.expected_faces
    );
    // No drift: the delay varies only by the quantum a face happens to complete in.
    let quantum_ms = QUANTUM as f64 * 1000.0 / f64::from(RATE);
    assert!(
        result.lag_max_ms - result.lag_min_ms <= quantum_ms + 1e-6,
        "delay drifted from {:.3} to {:.3} ms",
        result.lag_min_ms,
        result.lag_max_ms
    );
    assert!(result.lag_min_ms >= 0.0 && result.lag_max_ms < 60.0);
}

fn report(result: &SoakResult, seconds: u64, model: &str) {
    let rss: Vec<String> = result.rss_kib.iter().map(u64::to_string).collect();
    let json = format!(
        "{{\"audio_seconds\":{seconds},\"model\":{model:?},\"faces\":{},\"expected_faces\":{},\
         \"allocations_while_streaming\":{},\"delay_min_ms\":{:.3},\"delay_max_ms\":{:.3},\
         \"rss_kib\":[{}],\"wall_seconds\":{:.2}}}",
        result.faces,
        result.expected_faces,
        result.allocations,
        result.lag_min_ms,
        result.lag_max_ms,
        rss.join(","),
        result.cpu_seconds
    );
    println!("soak: {json}");
    if let Ok(path) = std::env::var("SOAK_JSON") {
        std::fs::write(&path, &json).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
}

#[test]
fn a_minute_of_audio_streams_without_allocating_or_drifting() {
    let result = soak(tiny_model(), 60, SHORT_STRETCHES);
    check(&result);
}

#[test]
#[ignore]
fn an_hour_of_audio_streams_without_allocating_or_drifting() {
    let seconds = std::env::var("SOAK_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3_600);
    let (model, name) = soak_model();
    let result = soak(model, seconds, LONG_STRETCHES);
    report(&result, seconds, &name);
    check(&result);
}
