//! Onset latency of the live path, measured as `bench/latency.mjs` measures it in the browser:
//! eight espeak-ng "aah" bursts after a 4 s speech lead-in over a -85 dBFS noise floor, the
//! engine configured as the worklet's `LiveSynth` (adaptive means, soft output, smoothing),
//! the inner lip height recorded after every 128-sample quantum. Lag = the time the opening
//! first reaches 50 % of the way from its level before the burst to its peak, minus the burst's
//! onset; the median over bursts.
//!
//! `cargo test --release --test realtime_latency -- --nocapture` prints the lags of the paper's
//! configuration and of the low-latency options. Needs espeak-ng and sox (skips without them,
//! fails without them under CI=true) and the committed default model.
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/prerequisite.rs"]
mod prerequisite;

use std::path::{Path, PathBuf};
use std::process::Command;

use lipsync_hmm::decoding::{realtime, LiveFace, RealtimeOptions, RealtimeSynth};
use lipsync_hmm::model::{from_bytes, Model};

const RATE: u32 = 48_000;
const QUANTUM: usize = 128;
/// Onset lag the live configuration must not exceed (ms): the target (measured 37.0 ms).
const ONSET_BOUND_MS: f64 = 40.0;
const SENTENCES: &str = "The quick brown fox jumps over the lazy dog. \
    Bin blue at F two now. Place green by D seven soon. \
    She sells sea shells by the sea shore, and the shells she sells are surely sea shells. \
    Lay white with J four please. A big pot of hot soup was set on the table. \
    How much wood would a woodchuck chuck if a woodchuck could chuck wood.";

/// The committed default model: without it the test fails (it is part of the repository).
fn model() -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default.lsm");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    from_bytes(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn read_wav(path: &Path) -> Vec<f32> {
    let mut reader = hound::WavReader::open(path).expect("sox output decodes");
    reader
        .samples::<i16>()
        .map(|s| f32::from(s.expect("16-bit sample")) / 32768.0)
        .collect()
}

/// espeak-ng to a 16-bit 48 kHz WAV through sox, with sox's extra effects.
fn speak(dir: &Path, name: &str, espeak_args: &[&str], sox_effects: &[&str]) -> Vec<f32> {
    let raw = dir.join(format!("{name}_raw.wav"));
    let out = dir.join(format!("{name}48.wav"));
    let ok = Command::new("espeak-ng")
        .args(espeak_args)
        .arg("-w")
        .arg(&raw)
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "espeak-ng {espeak_args:?}");
    let ok = Command::new("sox")
        .arg(&raw)
        .args(["-r", &RATE.to_string(), "-b", "16"])
        .arg(&out)
        .args(sox_effects)
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "sox {sox_effects:?}");
    read_wav(&out)
}

struct Burst {
    onset: f64,
}

/// `burstTrain` of `bench/run.mjs`: the same noise generator, lead-in and gaps.
fn burst_train(burst: &[f32], lead: &[f32]) -> (Vec<f32>, Vec<Burst>) {
    let rate = RATE as usize;
    let gap = (0.9 * RATE as f64).round() as usize;
    let lead_len = lead.len().min(4 * rate);
    let count = 8;
    let total = lead_len + gap + count * (burst.len() + gap);
    // JavaScript's `(seed * 1103515245 + 12345) >>> 0`: a product in doubles (rounded beyond
    // 2^53), then reduced modulo 2^32.
    let mut seed = 12345.0f64;
    let mut out: Vec<f32> = (0..total)
        .map(|_| {
            seed = (seed * 1_103_515_245.0 + 12345.0).rem_euclid(4_294_967_296.0);
            ((seed / 4_294_967_296.0 - 0.5) * 0.0002) as f32
        })
        .collect();
    for (o, &x) in out.iter_mut().zip(&lead[..lead_len]) {
        *o += x;
    }
    let mut bursts = Vec::new();
    let mut at = lead_len + gap;
    for _ in 0..count {
        for (o, &x) in out[at..].iter_mut().zip(burst) {
            *o += x;
        }
        bursts.push(Burst {
            onset: at as f64 / f64::from(RATE),
        });
        at += burst.len() + gap;
    }
    // The bench writes the train as 16-bit PCM before the browser reads it.
    for x in &mut out {
        *x = (x.clamp(-1.0, 1.0) * 32767.0).round() / 32768.0;
    }
    (out, bursts)
}

/// Inner lip height after every quantum (the latest face's of the live stream, provisional
/// faces included when the options make them; 0 before the first).
fn trace(model: &Model, options: RealtimeOptions, samples: &[f32]) -> Vec<f32> {
    let mut synth = RealtimeSynth::new(model.clone(), RATE, realtime::adaptive(), options)
        .expect("synthesiser for the default model");
    let mut opening = 0.0f32;
    samples
        .chunks_exact(QUANTUM)
        .map(|block| {
            synth.push_live(block, &mut |f: &LiveFace| {
                opening = f.face.shape.lip_height()
            });
            opening
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// (first movement, onset) lags in ms, medians over the bursts that got a response, as
/// `analyseLatency` computes them; and how many bursts responded.
fn lags(trace: &[f32], bursts: &[Burst]) -> (f64, f64, usize) {
    let time_of = |q: usize| ((q + 1) * QUANTUM) as f64 / f64::from(RATE);
    let index = |t: f64| {
        ((t * f64::from(RATE) / QUANTUM as f64).floor().max(0.0) as usize).min(trace.len() - 1)
    };
    let max = trace.iter().copied().fold(f32::MIN, f32::max);
    let min = trace.iter().copied().fold(f32::MAX, f32::min);
    let range = max - min;
    let (mut moves, mut onsets) = (Vec::new(), Vec::new());
    for b in bursts {
        let before: Vec<f64> = trace[index(b.onset - 0.3)..index(b.onset)]
            .iter()
            .map(|&v| f64::from(v))
            .collect();
        let baseline = if before.is_empty() {
            0.0
        } else {
            median(before)
        };
        // The bursts last about 0.9 s; the peak is looked for up to 0.3 s after the end.
        let peak = trace[index(b.onset)..=index(b.onset + 1.2)]
            .iter()
            .copied()
            .fold(f32::MIN, f32::max) as f64;
        // `analyseLatency`'s test, written so that a NaN also counts as no response.
        let responded = peak - baseline > 0.1 * f64::from(range) && range > 0.0;
        if !responded {
            continue;
        }
        let crossing = |fraction: f64| {
            let level = baseline + fraction * (peak - baseline);
            let mut q = index(b.onset);
            while q < trace.len() && f64::from(trace[q]) < level {
                q += 1;
            }
            (time_of(q) - b.onset) * 1000.0
        };
        moves.push(crossing(0.1));
        onsets.push(crossing(0.5));
    }
    let responded = onsets.len();
    (median(moves), median(onsets), responded)
}

fn workdir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("realtime_latency");
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn aah_bursts_open_the_mouth_quickly() {
    if !prerequisite::require("aah_bursts_open_the_mouth_quickly", &["espeak-ng", "sox"]) {
        return;
    }
    let model = model();
    let dir = workdir();
    let lead = speak(&dir, "speech", &[SENTENCES], &[]);
    let trim = [
        "silence", "1", "0.002", "-45d", "reverse", "silence", "1", "0.002", "-45d", "reverse",
    ];
    let aah = speak(&dir, "aah", &["-s", "120", "[[A:::::::]]"], &trim);
    let (samples, bursts) = burst_train(&aah, &lead);

    let measure = |name: &str, options: RealtimeOptions| {
        let (moved, onset, responded) = lags(&trace(&model, options, &samples), &bursts);
        println!("{name:<44} first movement {moved:5.1} ms, onset {onset:5.1} ms ({responded}/8)");
        assert_eq!(
            responded,
            bursts.len(),
            "{name}: every burst opens the mouth"
        );
        assert!(
            moved > 0.0,
            "{name}: a face cannot move before the sound starts"
        );
        (moved, onset)
    };
    let paper = measure(
        "worklet options, paper decoder",
        RealtimeOptions::recommended(),
    );
    let decisions = measure(
        "worklet options, low latency, decisions only",
        RealtimeOptions {
            fine_grid: false,
            ..RealtimeOptions::live()
        },
    );
    let maps_only = measure(
        "worklet options, 10 ms grid, maps only",
        RealtimeOptions {
            tentative_decisions: false,
            ..RealtimeOptions::live()
        },
    );
    let low = measure(
        "worklet options, 10 ms grid (the worklet)",
        RealtimeOptions::live(),
    );
    // The tentative decision after a face's third frame shows the decision 10 ms early.
    assert!(
        low.1 <= maps_only.1,
        "onset {:.1} ms with tentative decisions vs {:.1} ms with the maps alone",
        low.1,
        maps_only.1
    );
    // Provisional faces show the opening before its first decision.
    assert!(
        low.1 <= decisions.1,
        "onset {:.1} ms with the 10 ms grid vs {:.1} ms",
        low.1,
        decisions.1
    );
    // Early faces save the 20 ms delta lookahead on every face.
    assert!(
        low.1 <= paper.1 - 15.0,
        "onset {:.1} ms vs {:.1} ms",
        low.1,
        paper.1
    );
    assert!(
        low.0 <= paper.0 - 15.0,
        "movement {:.1} ms vs {:.1} ms",
        low.0,
        paper.0
    );
    // The target is 40 ms. The worklet's configuration (10 ms grid, tentative decisions)
    // measures 37.0 ms on the live face stream (18 Dec 2026, the default model; 41.2 ms with
    // the provisional-face maps alone, 65.9 ms on its 40 ms decisions alone).
    assert!(
        low.1 <= ONSET_BOUND_MS,
        "10 ms grid onset lag {:.1} ms (bound {ONSET_BOUND_MS} ms, target 40 ms)",
        low.1
    );

    let hard = RealtimeOptions {
        soft_temperature: None,
        ..RealtimeOptions::default()
    };
    let hard_paper = measure("hard output, paper decoder", hard.clone());
    let hard_onset = measure(
        "hard output, onsets at any position",
        RealtimeOptions {
            onset_any_position: true,
            ..hard
        },
    );
    // Decoding the first face after silence from its voiced part moves the mouth earlier and
    // never opens it later (the default model of 18 Dec 2026: first movement 74.9 -> 70.8 ms,
    // onset 114.9 ms both).
    assert!(
        hard_onset.0 < hard_paper.0,
        "onsets at any position, first movement: {:.1} ms vs {:.1} ms",
        hard_onset.0,
        hard_paper.0
    );
    assert!(
        hard_onset.1 <= hard_paper.1,
        "onsets at any position: {:.1} ms vs {:.1} ms",
        hard_onset.1,
        hard_paper.1
    );
}
