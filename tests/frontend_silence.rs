//! Silence threshold on real signals: bimodal speech with pauses, all speech, all silence,
//! digital silence, a single mode, and espeak-ng speech.
#![cfg(not(target_arch = "wasm32"))]

use std::path::PathBuf;

use lipsync_hmm::features::synthetic::{speech_like, speech_like_pauses};
use lipsync_hmm::features::{
    analyse, db_to_log_energy, log_energy_to_db, silence_threshold, Analysis, FrontEndConfig,
};

const RATE: u32 = 16_000;

fn analysis(samples: &[f32]) -> Analysis {
    analyse(samples, RATE, &FrontEndConfig::default()).expect("analysis")
}

fn voiced_fraction(a: &Analysis) -> f32 {
    a.voiced.iter().filter(|&&v| v).count() as f32 / a.voiced.len().max(1) as f32
}

/// Deterministic white noise at `db` (mean square), from an LCG.
fn noise(seconds: f32, db: f32, seed: u32) -> Vec<f32> {
    let mut state = seed;
    let amplitude = 10f32.powf(db / 20.0) * 3f32.sqrt();
    (0..(seconds * RATE as f32) as usize)
        .map(|_| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            amplitude * ((state >> 8) as f32 / (1u32 << 23) as f32 - 1.0)
        })
        .collect()
}

/// Frame `k` is centred at (10k + 5) ms; true when it lies at least `margin` s inside a pause
/// (`inside = true`) or inside speech (`inside = false`).
fn frame_well_inside(k: usize, pauses: &[(f64, f64)], margin: f64, inside: bool) -> bool {
    let t = (10 * k + 5) as f64 / 1000.0;
    let in_pause = pauses
        .iter()
        .any(|&(a, b)| t >= a + margin && t <= b - margin);
    let near_pause = pauses
        .iter()
        .any(|&(a, b)| t >= a - margin && t <= b + margin);
    if inside {
        in_pause
    } else {
        !near_pause
    }
}

#[test]
fn speech_with_pauses_is_split_at_the_mean_of_the_two_peaks() {
    let seconds = 8.0;
    let a = analysis(&speech_like(RATE, seconds, 4));
    let pauses = speech_like_pauses(seconds, 4);
    let threshold_db = log_energy_to_db(a.threshold);
    println!("bimodal: threshold {threshold_db:.1} dB");
    // Pauses at -65 dB, vowels -26..-14 dB: the mean of the peaks lies near -43 dB.
    assert!(
        (-50.0..=-38.0).contains(&threshold_db),
        "threshold {threshold_db} dB"
    );
    let (mut pause_ok, mut pause_n, mut speech_ok, mut speech_n) = (0, 0, 0, 0);
    for k in 0..a.voiced.len() {
        if frame_well_inside(k, &pauses, 0.03, true) {
            pause_n += 1;
            pause_ok += usize::from(!a.voiced[k]);
        } else if frame_well_inside(k, &pauses, 0.03, false) {
            speech_n += 1;
            speech_ok += usize::from(a.voiced[k]);
        }
    }
    println!("bimodal: {pause_ok}/{pause_n} pause frames silent, {speech_ok}/{speech_n} speech frames voiced");
    assert!(pause_ok as f32 >= 0.99 * pause_n as f32);
    assert!(speech_ok as f32 >= 0.97 * speech_n as f32);
}

#[test]
fn digital_silence_does_not_capture_the_silence_peak() {
    let speech = speech_like(RATE, 6.0, 8);
    let mut padded = vec![0.0; 2 * RATE as usize];
    padded.extend_from_slice(&speech);
    padded.extend(std::iter::repeat_n(0.0, RATE as usize));
    let plain = log_energy_to_db(analysis(&speech).threshold);
    let with_zeros = log_energy_to_db(analysis(&padded).threshold);
    println!("threshold {plain:.1} dB, with 3 s of digital silence {with_zeros:.1} dB");
    assert!((plain - with_zeros).abs() < 1.0);
}

#[test]
fn all_speech_is_voiced() {
    // The speech-like signal with its pauses cut out: syllables back to back.
    let seconds = 8.0;
    let speech = speech_like(RATE, seconds, 6);
    let pauses = speech_like_pauses(seconds, 6);
    let kept: Vec<f32> = speech
        .iter()
        .enumerate()
        .filter(|(n, _)| {
            let t = *n as f64 / f64::from(RATE);
            !pauses.iter().any(|&(a, b)| t >= a && t < b)
        })
        .map(|(_, &x)| x)
        .collect();
    let a = analysis(&kept);
    let fraction = voiced_fraction(&a);
    println!(
        "all speech: threshold {:.1} dB, {:.1} % voiced",
        log_energy_to_db(a.threshold),
        100.0 * fraction
    );
    assert!(fraction >= 0.98, "only {fraction} voiced");
}

#[test]
fn all_silence_is_silent() {
    for db in [-75.0, -60.0] {
        let a = analysis(&noise(3.0, db, 1));
        let fraction = voiced_fraction(&a);
        println!(
            "noise at {db} dB: threshold {:.1} dB, {:.1} % voiced",
            log_energy_to_db(a.threshold),
            100.0 * fraction
        );
        assert_eq!(fraction, 0.0, "noise at {db} dB");
    }
    let zeros = analysis(&vec![0.0; RATE as usize]);
    assert!(zeros.threshold.is_finite());
    assert!(zeros.voiced.iter().all(|v| !v));
    assert!(zeros.features.iter().flatten().all(|x| x.is_finite()));
}

#[test]
fn a_single_mode_is_speech_or_silence_by_level() {
    let cfg = FrontEndConfig::default();
    // Log energies spread over +-8 dB around one level (a unimodal histogram).
    let around = |db: f32| -> Vec<f32> {
        (0..600)
            .map(|i| {
                let u = (i as f32 * 0.618_034).fract() - 0.5;
                let v = (i as f32 * 0.414_214).fract() - 0.5;
                db_to_log_energy(db + 8.0 * (u + v))
            })
            .collect()
    };
    let loud = around(-28.0);
    let t = silence_threshold(&loud, &cfg);
    let voiced = loud.iter().filter(|&&e| e >= t).count();
    println!(
        "unimodal at -28 dB: threshold {:.1} dB",
        log_energy_to_db(t)
    );
    assert_eq!(voiced, loud.len());
    let quiet = around(-70.0);
    let t = silence_threshold(&quiet, &cfg);
    let voiced = quiet.iter().filter(|&&e| e >= t).count();
    println!(
        "unimodal at -70 dB: threshold {:.1} dB",
        log_energy_to_db(t)
    );
    assert_eq!(voiced, 0);
}

#[test]
fn short_calibration_still_finds_the_threshold() {
    // One and a half seconds: about 150 frames, a sparse histogram that smoothing holds together.
    let a = analysis(&speech_like(RATE, 1.5, 12));
    let db = log_energy_to_db(a.threshold);
    println!("1.5 s input: threshold {db:.1} dB");
    assert!((-52.0..=-36.0).contains(&db), "threshold {db} dB");
}

#[test]
fn espeak_fixture_pauses_are_silent() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/frontend/reference_16k.wav");
    let mut reader = hound::WavReader::open(path).expect("fixture WAV");
    let samples: Vec<f32> = reader
        .samples::<i16>()
        .map(|s| f32::from(s.expect("fixture decodes")) / 32768.0)
        .collect();
    let a = analysis(&samples);
    let db = log_energy_to_db(a.threshold);
    let fraction = voiced_fraction(&a);
    println!(
        "espeak: threshold {db:.1} dB, {:.1} % voiced",
        100.0 * fraction
    );
    // The fixture's pauses carry -60 dB noise.
    assert!(db > -55.0 && db < -25.0, "threshold {db} dB");
    assert!(
        (0.4..0.95).contains(&fraction),
        "voiced fraction {fraction}"
    );
    // espeak-ng ends with a 0.3 s pause.
    let tail = &a.voiced[a.voiced.len() - 25..];
    assert!(tail.iter().all(|v| !v), "trailing pause: {tail:?}");
}
