//! Acoustic front-end speed per second of audio, natively: `cargo bench --bench frontend`.
//! Prints a table first (best of several runs over 10 s of speech-like audio), then runs the
//! criterion benchmarks.

// Native only: criterion does not build for wasm32 (the browser bench measures wasm).
#[cfg(target_arch = "wasm32")]
fn main() {}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    native::main();
}

#[cfg(not(target_arch = "wasm32"))]
#[path = "common/quanta.rs"]
mod quanta;

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use std::hint::black_box;
    use std::time::{Duration, Instant};

    use super::quanta::stream_in_quanta;
    use criterion::{BenchmarkId, Criterion, Throughput};
    use lipsync_hmm::features::synthetic::speech_like;
    use lipsync_hmm::features::{analyse, FrontEndConfig, Normalisation, StreamingFrontEnd};

    const RATES: [u32; 5] = [16_000, 22_050, 44_100, 48_000, 96_000];
    const TABLE_SECONDS: f32 = 10.0;
    const RUNS: usize = 5;

    fn fixed() -> Normalisation {
        Normalisation::Fixed {
            means: [0.0; 13],
            threshold: -9.0,
            scales: [1.0; 13],
        }
    }

    fn run_batch(samples: &[f32], rate: u32, cfg: &FrontEndConfig) -> usize {
        analyse(samples, rate, cfg).map_or(0, |a| a.features.len())
    }

    fn best_of(mut f: impl FnMut() -> usize) -> Duration {
        (0..RUNS)
            .map(|_| {
                let start = Instant::now();
                black_box(f());
                start.elapsed()
            })
            .min()
            .unwrap_or_default()
    }

    fn print_table(cfg: &FrontEndConfig) {
        println!();
        println!("acoustic front end, native, per second of audio (best of {RUNS} runs over {TABLE_SECONDS} s)");
        println!("| rate (Hz) | FFT | batch (ms/s) | streaming, 128-sample blocks (ms/s) | streaming x real time |");
        println!("|---:|---:|---:|---:|---:|");
        for rate in RATES {
            let samples = speech_like(rate, TABLE_SECONDS, 1);
            let batch = best_of(|| run_batch(&samples, rate, cfg));
            let Ok(mut front) = StreamingFrontEnd::new(rate, cfg, fixed()) else {
                println!("| {rate} | front end rejected the rate |");
                continue;
            };
            let streaming = best_of(|| stream_in_quanta(&mut front, &samples));
            let per_second = |d: Duration| d.as_secs_f64() * 1000.0 / f64::from(TABLE_SECONDS);
            let fft = lipsync_hmm::features::FrameAnalyser::new(rate, cfg).fft_len();
            println!(
                "| {rate} | {fft} | {:.2} | {:.2} | {:.0} |",
                per_second(batch),
                per_second(streaming),
                1000.0 / per_second(streaming)
            );
        }
        println!();
    }

    pub fn main() {
        let cfg = FrontEndConfig::default();
        print_table(&cfg);

        let mut criterion = Criterion::default()
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2))
            .sample_size(10)
            .configure_from_args();
        let seconds = 2.0;
        let mut group = criterion.benchmark_group("frontend_2s_audio");
        group.throughput(Throughput::Elements(u64::from(seconds as u32)));
        for rate in [16_000, 48_000] {
            let samples = speech_like(rate, seconds, 1);
            group.bench_with_input(BenchmarkId::new("batch", rate), &samples, |b, s| {
                b.iter(|| run_batch(s, rate, &cfg))
            });
            if let Ok(mut front) = StreamingFrontEnd::new(rate, &cfg, fixed()) {
                group.bench_with_input(
                    BenchmarkId::new("streaming_128", rate),
                    &samples,
                    |b, s| b.iter(|| stream_in_quanta(&mut front, s)),
                );
            }
        }
        group.finish();
        criterion.final_summary();
    }
}
