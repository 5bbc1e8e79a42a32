//! Native speed of the whole pipeline: `cargo bench --bench pipeline`.
//!
//! Prints a table first (best of several runs over the same recording), then runs short
//! criterion benchmarks. With `BENCH_JSON=path` it writes the table as JSON and skips criterion
//! (this is how `npm run bench` calls it).
//!
//! Inputs, all optional:
//! - `LIPSYNC_MODEL`: model file (default `models/default.lsm`); without a model only the front
//!   end is measured, and the table says why.
//! - `BENCH_AUDIO`: a speech recording (WAV); default 20 s of the synthetic speech-like signal at
//!   48 kHz.
//! - `BENCH_STAGES=frontend`: measure the front end only (with the model's front-end
//!   configuration when there is a model); `npm run bench -- --only frontend` uses this.

#[path = "common/quanta.rs"]
mod quanta;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput};
use lipsync_hmm::audio::{decode_file, Audio};
use lipsync_hmm::decoding::offline::{decode_symbols, encode, face_symbols, voiced_faces};
use lipsync_hmm::decoding::RealtimeOptions;
use lipsync_hmm::decoding::{
    realtime, synthesize, DecodeSettings, FaceKind, LiveFace, RealtimeSynth, FRAMES_PER_FACE,
};
use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::features::{analyse, StreamingFrontEnd};
use lipsync_hmm::model::{from_bytes, Model};
use lipsync_hmm::smoothing::SmoothingSettings;
use quanta::{stream_in_quanta, QUANTUM};

const RUNS: usize = 5;

struct Input {
    audio: Audio,
    source: String,
}

fn load_input() -> Input {
    if let Ok(path) = std::env::var("BENCH_AUDIO") {
        match decode_file(Path::new(&path)) {
            Ok(audio) => {
                return Input {
                    audio,
                    source: path,
                }
            }
            Err(e) => eprintln!("BENCH_AUDIO={path}: {e}; using the synthetic signal"),
        }
    }
    Input {
        audio: Audio {
            samples: speech_like(48_000, 20.0, 7),
            sample_rate: 48_000,
        },
        source: "synthetic speech-like signal (features::synthetic::speech_like, seed 7)".into(),
    }
}

fn model_path() -> PathBuf {
    std::env::var_os("LIPSYNC_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default.lsm"))
}

fn load_model() -> Result<Model, String> {
    let path = model_path();
    let bytes = std::fs::read(&path).map_err(|e| {
        format!(
            "no model at {} ({e}); set LIPSYNC_MODEL to a trained .lsm",
            path.display()
        )
    })?;
    from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// A clock of the CPU time this thread has used, so that other processes on a shared machine
/// do not inflate the numbers (`CLOCK_THREAD_CPUTIME_ID`, nanosecond resolution), or wall-clock
/// time where that clock is unavailable.
#[derive(Clone, Copy)]
struct CpuClock {
    thread_cpu: bool,
}

impl CpuClock {
    fn new() -> Self {
        Self {
            thread_cpu: Self::thread_cpu_time().is_some(),
        }
    }

    fn thread_cpu_time() -> Option<Duration> {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; the call only writes into it.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        (rc == 0).then(|| Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32))
    }

    fn name(&self) -> &'static str {
        if self.thread_cpu {
            "thread CPU time"
        } else {
            "wall-clock time"
        }
    }

    fn now(&self, origin: Instant) -> Duration {
        if self.thread_cpu {
            Self::thread_cpu_time().unwrap_or_else(|| origin.elapsed())
        } else {
            origin.elapsed()
        }
    }
}

fn best_of(clock: CpuClock, mut f: impl FnMut() -> usize) -> Duration {
    let origin = Instant::now();
    (0..RUNS)
        .map(|_| {
            let start = clock.now(origin);
            black_box(f());
            clock.now(origin).saturating_sub(start)
        })
        .min()
        .unwrap_or_default()
}

/// One row: a stage and how fast it runs.
struct Row {
    key: &'static str,
    label: &'static str,
    seconds_per_second: f64,
    extra: Vec<(&'static str, f64)>,
}

/// Per-face cost of the live path: the time of the quanta between two 40 ms decisions (the
/// provisional faces between them included, when the options make them), over the whole
/// recording, as (mean, p99, max) in microseconds.
fn realtime_face_costs(
    clock: CpuClock,
    synth: &mut RealtimeSynth,
    samples: &[f32],
) -> (f64, f64, f64, usize) {
    synth.reset();
    let origin = Instant::now();
    let mut costs: Vec<f64> = Vec::with_capacity(samples.len() / 1000 + 8);
    let mut pending = Duration::ZERO;
    for block in samples.chunks(QUANTUM) {
        let mut faces = 0usize;
        let start = clock.now(origin);
        synth.push_live(block, &mut |f: &LiveFace| {
            faces += usize::from(f.kind == FaceKind::Decision);
            black_box(f);
        });
        pending += clock.now(origin).saturating_sub(start);
        if faces > 0 {
            let each = pending.as_secs_f64() * 1e6 / faces as f64;
            costs.extend(std::iter::repeat_n(each, faces));
            pending = Duration::ZERO;
        }
    }
    if costs.is_empty() {
        return (0.0, 0.0, 0.0, 0);
    }
    let mean = costs.iter().sum::<f64>() / costs.len() as f64;
    costs.sort_by(f64::total_cmp);
    let p99 = costs[((costs.len() as f64 * 0.99) as usize).min(costs.len() - 1)];
    (mean, p99, costs[costs.len() - 1], costs.len())
}

/// Where offline synthesis spends its time, in ms per second of audio: front end, vector
/// quantisation, search, smoothing (best of the runs for each).
fn offline_breakdown(
    clock: CpuClock,
    model: &Model,
    samples: &[f32],
    rate: u32,
    decode: &DecodeSettings,
) -> Vec<(&'static str, f64)> {
    let seconds = samples.len() as f64 / f64::from(rate);
    let per_second = |d: Duration| d.as_secs_f64() * 1000.0 / seconds;
    let Ok(analysis) = analyse(samples, rate, &model.frontend) else {
        return vec![];
    };
    let front = best_of(clock, || {
        analyse(samples, rate, &model.frontend).map_or(0, |a| a.features.len())
    });
    let vq = best_of(clock, || {
        analysis
            .features
            .iter()
            .map(|f| encode(model, f)[0] as usize)
            .sum()
    });
    let symbols = face_symbols(model, &analysis);
    let voiced = voiced_faces(&analysis, symbols.len() / FRAMES_PER_FACE, decode);
    let search = best_of(clock, || {
        decode_symbols(model, decode, &symbols, &voiced, &mut |_| {}).len()
    });
    vec![
        ("front_end_ms_per_s", per_second(front)),
        ("vq_ms_per_s", per_second(vq)),
        ("search_ms_per_s", per_second(search)),
    ]
}

/// `BENCH_STAGES=frontend`: only the front-end rows.
fn frontend_only() -> bool {
    std::env::var("BENCH_STAGES").is_ok_and(|s| s == "frontend")
}

fn measure(clock: CpuClock, input: &Input, model: Option<&Model>) -> Vec<Row> {
    let Audio {
        samples,
        sample_rate: rate,
    } = &input.audio;
    let rate = *rate;
    let seconds = samples.len() as f64 / f64::from(rate);
    let speed = |d: Duration| seconds / d.as_secs_f64().max(1e-12);
    let cfg = model.map(|m| m.frontend.clone()).unwrap_or_default();
    let mut rows = Vec::new();

    let batch = best_of(clock, || {
        analyse(samples, rate, &cfg).map_or(0, |a| a.features.len())
    });
    rows.push(Row {
        key: "frontend_batch",
        label: "front end, batch",
        seconds_per_second: speed(batch),
        extra: vec![],
    });
    if let Ok(mut front) = StreamingFrontEnd::new(rate, &cfg, realtime::adaptive()) {
        let streaming = best_of(clock, || stream_in_quanta(&mut front, samples));
        rows.push(Row {
            key: "frontend_streaming",
            label: "front end, streaming (128-sample quanta)",
            seconds_per_second: speed(streaming),
            extra: vec![],
        });
    }
    let Some(model) = model else {
        return rows;
    };
    if frontend_only() {
        return rows;
    }
    let smoothing = SmoothingSettings::default();
    // The paper's real-time decoder (hard output), and the worklet's configuration
    // (`RealtimeOptions::live()`, what `wasm::engine::LiveSynth` runs).
    let paper = RealtimeOptions {
        smoothing: smoothing.clone(),
        ..RealtimeOptions::default()
    };
    let live = RealtimeOptions {
        smoothing: smoothing.clone(),
        ..RealtimeOptions::live()
    };
    let live_decisions = RealtimeOptions {
        fine_grid: false,
        ..live.clone()
    };
    for (key, label, options) in [
        (
            "realtime_step",
            "real-time step (front end + decoder + smoothing)",
            paper,
        ),
        (
            "realtime_step_live_decisions",
            "real-time step as in the worklet, 40 ms decisions only",
            live_decisions,
        ),
        (
            "realtime_step_live",
            "real-time step as in the worklet (soft, low latency, 10 ms grid)",
            live,
        ),
    ] {
        match RealtimeSynth::new(model.clone(), rate, realtime::adaptive(), options) {
            Ok(mut synth) => {
                let mut best = (f64::MAX, 0.0, 0.0, 0);
                for _ in 0..RUNS {
                    let run = realtime_face_costs(clock, &mut synth, samples);
                    if run.0 < best.0 {
                        best = run;
                    }
                }
                let (mean, p99, max, faces) = best;
                rows.push(Row {
                    key,
                    label,
                    seconds_per_second: 40_000.0 / mean.max(1e-9),
                    extra: vec![
                        ("mean_us_per_face", mean),
                        ("p99_us_per_face", p99),
                        ("max_us_per_face", max),
                        ("faces", faces as f64),
                    ],
                });
            }
            Err(e) => eprintln!("real-time synthesiser: {e}"),
        }
    }
    for (key, label, decode) in [
        (
            "offline_paper",
            "offline synthesis, paper search",
            DecodeSettings::paper(),
        ),
        (
            "offline_exact",
            "offline synthesis, exact search",
            DecodeSettings::default(),
        ),
    ] {
        let took = best_of(clock, || {
            synthesize(model, samples, rate, &decode, &smoothing).map_or(0, |t| t.frames.len())
        });
        rows.push(Row {
            key,
            label,
            seconds_per_second: speed(took),
            extra: offline_breakdown(clock, model, samples, rate, &decode),
        });
    }
    rows
}

fn print_table(clock: CpuClock, input: &Input, model_note: &str, rows: &[Row]) {
    println!();
    println!(
        "native pipeline speed, best of {RUNS} runs over {:.1} s of {} at {} Hz, {}",
        input.audio.seconds(),
        input.source,
        input.audio.sample_rate,
        clock.name()
    );
    println!("model: {model_note}");
    println!("| stage | seconds of audio per second | notes |");
    println!("|---|---:|---|");
    for row in rows {
        let notes: Vec<String> = row
            .extra
            .iter()
            .map(|(k, v)| format!("{k} {v:.2}"))
            .collect();
        println!(
            "| {} | {:.0} | {} |",
            row.label,
            row.seconds_per_second,
            notes.join(", ")
        );
    }
    println!();
}

fn write_json(
    path: &Path,
    clock: CpuClock,
    input: &Input,
    model_note: &str,
    rows: &[Row],
) -> std::io::Result<()> {
    let mut stages = serde_json::Map::new();
    for row in rows {
        let mut entry = serde_json::Map::new();
        entry.insert("label".into(), row.label.into());
        entry.insert(
            "audio_seconds_per_second".into(),
            row.seconds_per_second.into(),
        );
        for (k, v) in &row.extra {
            entry.insert((*k).into(), (*v).into());
        }
        stages.insert(row.key.into(), entry.into());
    }
    let doc = serde_json::json!({
        "audio": input.source,
        "audio_seconds": input.audio.seconds(),
        "sample_rate": input.audio.sample_rate,
        "runs": RUNS,
        "clock": clock.name(),
        "model": model_note,
        "stages": stages,
    });
    std::fs::write(path, serde_json::to_string_pretty(&doc).unwrap_or_default())
}

fn run_criterion(input: &Input, model: Option<&Model>) {
    let mut criterion = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(10)
        .configure_from_args();
    let rate = input.audio.sample_rate;
    let clip = &input.audio.samples[..input.audio.samples.len().min(rate as usize * 4)];
    let seconds = clip.len() as f64 / f64::from(rate);
    let mut group = criterion.benchmark_group("pipeline_4s_audio");
    group.throughput(Throughput::Elements(seconds.round() as u64));
    let cfg = model.map(|m| m.frontend.clone()).unwrap_or_default();
    group.bench_with_input(BenchmarkId::new("frontend_batch", rate), clip, |b, s| {
        b.iter(|| analyse(s, rate, &cfg).map_or(0, |a| a.features.len()))
    });
    if let Some(model) = model {
        let smoothing = SmoothingSettings::default();
        if let Ok(mut synth) = RealtimeSynth::new(
            model.clone(),
            rate,
            realtime::adaptive(),
            RealtimeOptions {
                smoothing: smoothing.clone(),
                ..RealtimeOptions::default()
            },
        ) {
            group.bench_with_input(BenchmarkId::new("realtime", rate), clip, |b, s| {
                b.iter(|| {
                    let mut faces = 0usize;
                    for block in s.chunks(QUANTUM) {
                        synth.push(block, &mut |_| faces += 1);
                    }
                    faces
                })
            });
        }
        for (name, decode) in [
            ("offline_paper", DecodeSettings::paper()),
            ("offline_exact", DecodeSettings::default()),
        ] {
            group.bench_with_input(BenchmarkId::new(name, rate), clip, |b, s| {
                b.iter(|| {
                    synthesize(model, s, rate, &decode, &smoothing).map_or(0, |t| t.frames.len())
                })
            });
        }
    }
    group.finish();
    criterion.final_summary();
}

fn main() {
    let input = load_input();
    let model = load_model();
    let model_note = match &model {
        Ok(m) => format!(
            "{} ({} states, {} sequences, corpus {})",
            model_path().display(),
            m.states.len(),
            m.sequences.len(),
            m.provenance.corpus
        ),
        Err(why) => {
            eprintln!("{why}: measuring the front end only");
            format!("none: {why}")
        }
    };
    let model = model.ok();
    let clock = CpuClock::new();
    let rows = measure(clock, &input, model.as_ref());
    print_table(clock, &input, &model_note, &rows);
    if let Some(path) = std::env::var_os("BENCH_JSON") {
        let path = PathBuf::from(path);
        if let Err(e) = write_json(&path, clock, &input, &model_note, &rows) {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        println!("wrote {}", path.display());
        return;
    }
    run_criterion(&input, model.as_ref());
}
