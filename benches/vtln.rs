//! Cost of vocal-tract-length normalisation, natively: `cargo bench --bench vtln`.
//! Prints, best of several runs: the live warp estimate's cost per 40 ms of audio on top of the
//! streaming front end (the default model's codebooks, 48 kHz, 128-sample blocks), and the
//! offline search's cost against one offline decode of the same audio.

// Native only, like the other benches (the browser bench measures wasm).
#[cfg(target_arch = "wasm32")]
fn main() {}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    native::main();
}

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use std::hint::black_box;
    use std::time::{Duration, Instant};

    use lipsync_hmm::decoding::realtime::{adaptive, warp_reference};
    use lipsync_hmm::decoding::{
        search_warp, synthesize, DecodeSettings, WarpCriterion, WarpSearch,
    };
    use lipsync_hmm::features::synthetic::speech_like;
    use lipsync_hmm::features::{LiveWarpSettings, StreamFrame, StreamingFrontEnd};
    use lipsync_hmm::model::{from_bytes, Model};
    use lipsync_hmm::smoothing::SmoothingSettings;

    const SECONDS: f32 = 20.0;
    const RUNS: usize = 7;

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

    fn stream(model: &Model, samples: &[f32], rate: u32, live: bool) -> usize {
        let mut fe =
            StreamingFrontEnd::with_priors(rate, &model.frontend, adaptive(), model.priors.clone())
                .expect("front end");
        if live {
            fe.set_live_warp(LiveWarpSettings::recommended(), warp_reference(model))
                .expect("live warp");
        }
        let mut n = 0usize;
        for block in samples.chunks(128) {
            fe.push(block, &mut |f: &StreamFrame| n += f.voiced as usize);
        }
        n
    }

    pub fn main() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.lsm");
        let model = from_bytes(&std::fs::read(path).expect("read the default model"))
            .expect("parse the default model");
        let per_40ms = |d: Duration| d.as_secs_f64() * 1e6 / (f64::from(SECONDS) * 25.0);
        println!();
        println!("VTLN, native, best of {RUNS} runs over {SECONDS} s of speech-like audio");
        println!("| rate (Hz) | streaming front end (us / 40 ms) | with the live warp estimate | estimate alone |");
        println!("|---:|---:|---:|---:|");
        for rate in [16_000u32, 48_000] {
            let samples = speech_like(rate, SECONDS, 3);
            let plain = best_of(|| stream(&model, &samples, rate, false));
            let live = best_of(|| stream(&model, &samples, rate, true));
            println!(
                "| {rate} | {:.2} | {:.2} | {:.2} |",
                per_40ms(plain),
                per_40ms(live),
                per_40ms(live) - per_40ms(plain)
            );
        }
        let rate = 16_000;
        let samples = speech_like(rate, SECONDS, 3);
        let decode = DecodeSettings::recommended();
        let one = best_of(|| {
            synthesize(
                &model,
                &samples,
                rate,
                &decode,
                &SmoothingSettings::default(),
            )
            .map_or(0, |t| t.frames.len())
        });
        println!();
        println!("| offline, {SECONDS} s at {rate} Hz | ms | x one decode |");
        println!("|---|---:|---:|");
        println!(
            "| decode (exact search, soft output, refiners) | {:.1} | 1 |",
            one.as_secs_f64() * 1e3
        );
        for criterion in [WarpCriterion::Distortion, WarpCriterion::Likelihood] {
            let search = WarpSearch {
                criterion,
                ..WarpSearch::recommended()
            };
            let t = best_of(|| {
                search_warp(&model, &samples, rate, &search, &decode).map_or(0, |c| c.0.index)
            });
            println!(
                "| search, {criterion:?}, {} warps | {:.1} | {:.2} |",
                search.warps.len(),
                t.as_secs_f64() * 1e3,
                t.as_secs_f64() / one.as_secs_f64()
            );
        }
    }
}
