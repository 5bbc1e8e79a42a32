//! Native speed of the whole pipeline: `cargo bench --bench pipeline`.
//!
//! Prints a table first (the median of several runs over the same recording, with the fastest
//! and slowest), then runs short criterion benchmarks. With `BENCH_JSON=path` it writes the table
//! as JSON and skips criterion (this is how `npm run bench` calls it). Each decoder is timed with
//! the paper's settings and with the product's (soft output, voicing, refiners: what the CLI, the
//! file mode and the worklet run). A stage that fails or produces nothing stops the bench with
//! an error instead of reporting a speed.
//!
//! Inputs, all optional:
//! - `LIPSYNC_MODEL`: model file (default `models/default.lsm`); without a model only the front
//!   end is measured, and the table says why.
//! - `BENCH_AUDIO`: a speech recording (WAV, MP3, OGG, FLAC), or `synthetic` for 20 s of the
//!   synthetic speech-like signal at 48 kHz (also the default when unset). A recording that cannot
//!   be decoded is an error.
//! - `BENCH_STAGES=frontend`: measure the front end only (with the model's front-end
//!   configuration when there is a model); `npm run bench -- --only frontend` uses this.
//!   `BENCH_STAGES=realtime`: the front end and the real-time step only (no offline synthesis).

#[path = "common/quanta.rs"]
mod quanta;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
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

/// Why the bench stops: a stage failed or measured nothing.
type BenchResult<T> = Result<T, String>;

struct Input {
    audio: Audio,
    source: String,
}

fn load_input() -> BenchResult<Input> {
    match std::env::var("BENCH_AUDIO") {
        Ok(path) if path != "synthetic" => {
            let audio =
                decode_file(Path::new(&path)).map_err(|e| format!("BENCH_AUDIO={path}: {e}"))?;
            Ok(Input {
                audio,
                source: path,
            })
        }
        _ => Ok(Input {
            audio: Audio {
                samples: speech_like(48_000, 20.0, 7),
                sample_rate: 48_000,
            },
            source: "synthetic speech-like signal (features::synthetic::speech_like, seed 7)"
                .into(),
        }),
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

/// The run times of one stage: the median run and the fastest and slowest.
#[derive(Clone, Copy)]
struct Runs {
    median: Duration,
    fastest: Duration,
    slowest: Duration,
}

impl Runs {
    fn of(mut times: Vec<Duration>) -> Self {
        times.sort();
        let n = times.len();
        let median = if n % 2 == 1 {
            times[n / 2]
        } else {
            (times[n / 2 - 1] + times[n / 2]) / 2
        };
        Self {
            median,
            fastest: times[0],
            slowest: times[n - 1],
        }
    }
}

/// Times `RUNS` runs of `stage`, which returns how many items (frames, faces) it produced; a
/// stage that fails or produces nothing is an error, not a speed.
fn timed(
    clock: CpuClock,
    name: &str,
    mut stage: impl FnMut() -> BenchResult<usize>,
) -> BenchResult<Runs> {
    let origin = Instant::now();
    let mut times = Vec::with_capacity(RUNS);
    for _ in 0..RUNS {
        let start = clock.now(origin);
        let produced = black_box(stage().map_err(|e| format!("{name}: {e}"))?);
        times.push(clock.now(origin).saturating_sub(start));
        if produced == 0 {
            return Err(format!("{name}: produced nothing"));
        }
    }
    Ok(Runs::of(times))
}

/// One row: a stage and how fast it runs (median run; fastest and slowest as extras).
struct Row {
    key: &'static str,
    label: &'static str,
    seconds_per_second: f64,
    extra: Vec<(&'static str, f64)>,
}

impl Row {
    fn new(key: &'static str, label: &'static str, audio_seconds: f64, runs: Runs) -> Self {
        let speed = |d: Duration| audio_seconds / d.as_secs_f64().max(1e-12);
        Self {
            key,
            label,
            seconds_per_second: speed(runs.median),
            extra: vec![
                ("slowest_audio_seconds_per_second", speed(runs.slowest)),
                ("fastest_audio_seconds_per_second", speed(runs.fastest)),
            ],
        }
    }
}

/// Per-face cost of the live path over the whole recording: the time of the quanta between two
/// 40 ms decisions (the provisional faces between them included when the options make them),
/// as (mean, p99, max) in microseconds, and the number of decisions. The clock is read only
/// after a quantum that completed a decision: reading the thread's CPU time is a system call
/// of about a microsecond, which read around every quantum would add 30 of to each face.
fn realtime_face_costs(
    clock: CpuClock,
    synth: &mut RealtimeSynth,
    samples: &[f32],
) -> BenchResult<(f64, f64, f64, usize)> {
    synth.reset();
    let origin = Instant::now();
    let mut costs: Vec<f64> = Vec::with_capacity(samples.len() / 1000 + 8);
    let mut since = clock.now(origin);
    for block in samples.chunks(QUANTUM) {
        let mut faces = 0usize;
        synth.push_live(block, &mut |f: &LiveFace| {
            faces += usize::from(f.kind == FaceKind::Decision);
            black_box(f);
        });
        if faces > 0 {
            let now = clock.now(origin);
            let each = now.saturating_sub(since).as_secs_f64() * 1e6 / faces as f64;
            costs.extend(std::iter::repeat_n(each, faces));
            since = now;
        }
    }
    if costs.is_empty() {
        return Err("the real-time synthesiser produced no faces".into());
    }
    let mean = costs.iter().sum::<f64>() / costs.len() as f64;
    costs.sort_by(f64::total_cmp);
    let p99 = costs[((costs.len() as f64 * 0.99) as usize).min(costs.len() - 1)];
    Ok((mean, p99, costs[costs.len() - 1], costs.len()))
}

/// Where offline synthesis spends its time, in ms per second of audio: front end, vector
/// quantisation, search (median runs).
fn offline_breakdown(
    clock: CpuClock,
    model: &Model,
    samples: &[f32],
    rate: u32,
    decode: &DecodeSettings,
) -> BenchResult<Vec<(&'static str, f64)>> {
    let seconds = samples.len() as f64 / f64::from(rate);
    let per_second = |r: Runs| r.median.as_secs_f64() * 1000.0 / seconds;
    let analysis =
        analyse(samples, rate, &model.frontend).map_err(|e| format!("front end: {e}"))?;
    let front = timed(clock, "front end", || {
        analyse(samples, rate, &model.frontend)
            .map(|a| a.features.len())
            .map_err(|e| e.to_string())
    })?;
    let vq = timed(clock, "vector quantisation", || {
        Ok(analysis
            .features
            .iter()
            .map(|f| usize::from(encode(model, f)[0]) + 1)
            .sum())
    })?;
    let symbols = face_symbols(model, &analysis);
    let voiced = voiced_faces(&analysis, symbols.len() / FRAMES_PER_FACE, decode);
    let search = timed(clock, "search", || {
        Ok(decode_symbols(model, decode, &symbols, &voiced, &mut |_| {}).len())
    })?;
    Ok(vec![
        ("front_end_ms_per_s", per_second(front)),
        ("vq_ms_per_s", per_second(vq)),
        ("search_ms_per_s", per_second(search)),
    ])
}

/// `BENCH_STAGES=frontend`: only the front-end rows.
fn frontend_only() -> bool {
    std::env::var("BENCH_STAGES").is_ok_and(|s| s == "frontend")
}

/// `BENCH_STAGES=realtime`: the front-end and real-time rows, no offline synthesis.
fn realtime_only() -> bool {
    std::env::var("BENCH_STAGES").is_ok_and(|s| s == "realtime")
}

/// The real-time configurations timed: the paper's decoder, the product's (`--realtime`, the
/// file mode's `realtime`) and the worklet's (`LiveSynth`).
fn realtime_configurations() -> [(&'static str, &'static str, RealtimeOptions); 4] {
    [
        (
            "realtime_step",
            "real-time step, the paper's decoder (hard output)",
            RealtimeOptions::default(),
        ),
        (
            "realtime_step_recommended",
            "real-time step, the product's decoder (soft, voicing, refiner)",
            RealtimeOptions::recommended(),
        ),
        (
            "realtime_step_live_decisions",
            "real-time step as in the worklet, 40 ms decisions only (no 10 ms grid)",
            RealtimeOptions {
                fine_grid: false,
                ..RealtimeOptions::live()
            },
        ),
        (
            "realtime_step_live",
            "real-time step as in the worklet (the product's, early faces, 10 ms grid)",
            RealtimeOptions::live(),
        ),
    ]
}

/// The offline configurations timed: each search with the paper's settings and the product's.
fn offline_configurations() -> [(&'static str, &'static str, DecodeSettings); 4] {
    [
        (
            "offline_paper",
            "offline, paper search, the paper's decoder",
            DecodeSettings::paper(),
        ),
        (
            "offline_exact",
            "offline, exact search, the paper's decoder",
            DecodeSettings::default(),
        ),
        (
            "offline_paper_recommended",
            "offline, paper search, the product's decoder",
            DecodeSettings {
                search: lipsync_hmm::decoding::SearchKind::Paper,
                ..DecodeSettings::recommended()
            },
        ),
        (
            "offline_exact_recommended",
            "offline, exact search, the product's decoder (the CLI's default)",
            DecodeSettings::recommended(),
        ),
    ]
}

/// The real-time rows. The configurations take turns run by run, so that a change of load on
/// a shared machine weighs on all of them alike, and the 10 ms grid's cost is also given as
/// its ratio to the decisions-only step of the same turn (median over the turns).
fn realtime_rows(
    clock: CpuClock,
    model: &Model,
    samples: &[f32],
    rate: u32,
) -> BenchResult<Vec<Row>> {
    let configurations = realtime_configurations();
    let mut synths = Vec::with_capacity(configurations.len());
    for (_, label, options) in &configurations {
        synths.push(
            RealtimeSynth::new(model.clone(), rate, realtime::adaptive(), options.clone())
                .map_err(|e| format!("{label}: {e}"))?,
        );
    }
    let mut runs = vec![Vec::with_capacity(RUNS); configurations.len()];
    for _ in 0..RUNS {
        for ((_, label, _), (synth, runs)) in configurations
            .iter()
            .zip(synths.iter_mut().zip(runs.iter_mut()))
        {
            runs.push(
                realtime_face_costs(clock, synth, samples).map_err(|e| format!("{label}: {e}"))?,
            );
        }
    }
    let position = |key: &str| configurations.iter().position(|(k, _, _)| *k == key);
    let fine_ratio = match (
        position("realtime_step_live"),
        position("realtime_step_live_decisions"),
    ) {
        (Some(fine), Some(decisions)) => {
            let mut ratios: Vec<f64> = runs[fine]
                .iter()
                .zip(&runs[decisions])
                .map(|(f, d)| f.0 / d.0.max(1e-9))
                .collect();
            ratios.sort_by(f64::total_cmp);
            Some((fine, ratios[RUNS / 2]))
        }
        _ => None,
    };
    let mut rows = Vec::with_capacity(configurations.len());
    for (i, ((key, label, _), mut runs)) in configurations.into_iter().zip(runs).enumerate() {
        runs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mean, p99, max, faces) = runs[RUNS / 2];
        let mut extra = vec![
            ("mean_us_per_face", mean),
            ("p99_us_per_face", p99),
            ("max_us_per_face", max),
            ("fastest_run_mean_us_per_face", runs[0].0),
            ("slowest_run_mean_us_per_face", runs[RUNS - 1].0),
            ("faces", faces as f64),
        ];
        if let Some((_, ratio)) = fine_ratio.filter(|(fine, _)| *fine == i) {
            extra.push(("cost_ratio_to_decisions_only", ratio));
        }
        rows.push(Row {
            key,
            label,
            seconds_per_second: 40_000.0 / mean.max(1e-9),
            extra,
        });
    }
    Ok(rows)
}

fn measure(clock: CpuClock, input: &Input, model: Option<&Model>) -> BenchResult<Vec<Row>> {
    let Audio {
        samples,
        sample_rate: rate,
    } = &input.audio;
    let rate = *rate;
    let seconds = samples.len() as f64 / f64::from(rate);
    let cfg = model.map(|m| m.frontend.clone()).unwrap_or_default();
    let mut rows = Vec::new();

    let batch = timed(clock, "front end, batch", || {
        analyse(samples, rate, &cfg)
            .map(|a| a.features.len())
            .map_err(|e| e.to_string())
    })?;
    rows.push(Row::new(
        "frontend_batch",
        "front end, batch",
        seconds,
        batch,
    ));
    let mut front = StreamingFrontEnd::new(rate, &cfg, realtime::adaptive())
        .map_err(|e| format!("streaming front end: {e}"))?;
    let streaming = timed(clock, "front end, streaming", || {
        Ok(stream_in_quanta(&mut front, samples))
    })?;
    rows.push(Row::new(
        "frontend_streaming",
        "front end, streaming (128-sample quanta)",
        seconds,
        streaming,
    ));
    let Some(model) = model else {
        return Ok(rows);
    };
    if frontend_only() {
        return Ok(rows);
    }
    rows.extend(realtime_rows(clock, model, samples, rate)?);
    if realtime_only() {
        return Ok(rows);
    }
    let smoothing = SmoothingSettings::default();
    for (key, label, decode) in offline_configurations() {
        let took = timed(clock, label, || {
            synthesize(model, samples, rate, &decode, &smoothing)
                .map(|t| t.frames.len())
                .map_err(|e| e.to_string())
        })?;
        let mut row = Row::new(key, label, seconds, took);
        row.extra.extend(
            offline_breakdown(clock, model, samples, rate, &decode)
                .map_err(|e| format!("{label}: {e}"))?,
        );
        rows.push(row);
    }
    Ok(rows)
}

fn print_table(clock: CpuClock, input: &Input, model_note: &str, rows: &[Row]) {
    println!();
    println!(
        "native pipeline speed, median of {RUNS} runs (slowest-fastest in brackets) over {:.1} s of {} at {} Hz, {}",
        input.audio.seconds(),
        input.source,
        input.audio.sample_rate,
        clock.name()
    );
    println!("model: {model_note}");
    println!("| stage | seconds of audio per second | notes |");
    println!("|---|---:|---|");
    for row in rows {
        let extra = |key: &str| row.extra.iter().find(|(k, _)| *k == key).map(|(_, v)| *v);
        let range = match (
            extra("slowest_audio_seconds_per_second"),
            extra("fastest_audio_seconds_per_second"),
        ) {
            (Some(slow), Some(fast)) => format!(" ({slow:.0}-{fast:.0})"),
            _ => String::new(),
        };
        let notes: Vec<String> = row
            .extra
            .iter()
            .filter(|(k, _)| !k.ends_with("est_audio_seconds_per_second"))
            .map(|(k, v)| format!("{k} {v:.2}"))
            .collect();
        println!(
            "| {} | {:.0}{range} | {} |",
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
    let text = serde_json::to_string_pretty(&doc).map_err(std::io::Error::other)?;
    std::fs::write(path, text)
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
        b.iter(|| {
            analyse(s, rate, &cfg)
                .expect("the front end analyses the clip")
                .features
                .len()
        })
    });
    if let Some(model) = model {
        for (key, label, options) in realtime_configurations() {
            let mut synth = RealtimeSynth::new(model.clone(), rate, realtime::adaptive(), options)
                .unwrap_or_else(|e| panic!("{label}: {e}"));
            group.bench_with_input(BenchmarkId::new(key, rate), clip, |b, s| {
                b.iter(|| {
                    let mut faces = 0usize;
                    // The live stream, so the 10 ms grid's faces are part of the cost.
                    for block in s.chunks(QUANTUM) {
                        synth.push_live(block, &mut |f: &LiveFace| {
                            faces += usize::from(f.kind == FaceKind::Decision)
                        });
                    }
                    faces
                })
            });
        }
        let smoothing = SmoothingSettings::default();
        for (key, label, decode) in offline_configurations() {
            group.bench_with_input(BenchmarkId::new(key, rate), clip, |b, s| {
                b.iter(|| {
                    synthesize(model, s, rate, &decode, &smoothing)
                        .unwrap_or_else(|e| panic!("{label}: {e}"))
                        .frames
                        .len()
                })
            });
        }
    }
    group.finish();
    criterion.final_summary();
}

fn main() -> ExitCode {
    let input = match load_input() {
        Ok(input) => input,
        Err(why) => {
            eprintln!("bench: {why}");
            return ExitCode::FAILURE;
        }
    };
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
    let rows = match measure(clock, &input, model.as_ref()) {
        Ok(rows) => rows,
        Err(why) => {
            eprintln!("bench: {why}");
            return ExitCode::FAILURE;
        }
    };
    print_table(clock, &input, &model_note, &rows);
    if let Some(path) = std::env::var_os("BENCH_JSON") {
        let path = PathBuf::from(path);
        if let Err(e) = write_json(&path, clock, &input, &model_note, &rows) {
            eprintln!("cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        println!("wrote {}", path.display());
        return ExitCode::SUCCESS;
    }
    run_criterion(&input, model.as_ref());
    ExitCode::SUCCESS
}
