//! Streaming equals batch, whatever the block sizes: the front end (against `analyse`) and the
//! real-time decoder (against the same decoder fed from a batch analysis, and against the
//! 128-sample quanta of `run_realtime`).
#![cfg(not(target_arch = "wasm32"))]

mod robustness_support;

use lipsync_hmm::decoding::RealtimeOptions;
use lipsync_hmm::decoding::{realtime, run_realtime, FaceFrame, RealtimeDecoder, RealtimeSynth};
use lipsync_hmm::features::{analyse, Normalisation, StreamFrame, StreamingFrontEnd};
use lipsync_hmm::model::Model;
use proptest::prelude::*;
use robustness_support::*;
use std::sync::OnceLock;

/// Cuts `samples` into blocks of the given sizes, used in turn.
fn blocks<'a>(samples: &'a [f32], sizes: &'a [usize]) -> impl Iterator<Item = &'a [f32]> {
    let mut at = 0;
    let mut k = 0;
    // Empty blocks are legal input, but a list of only empty blocks would never end.
    let all_empty = sizes.iter().all(|&s| s == 0);
    std::iter::from_fn(move || {
        if at >= samples.len() {
            return None;
        }
        let wanted = if all_empty { 1 } else { sizes[k % sizes.len()] };
        let n = wanted.min(samples.len() - at);
        k += 1;
        let block = &samples[at..at + n];
        at += n;
        Some(block)
    })
}

fn model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(tiny_model)
}

fn fixed_from_batch(model: &Model, samples: &[f32], rate: u32) -> Normalisation {
    let a = analyse(samples, rate, &model.frontend).expect("analyse");
    Normalisation::fixed_from(&a)
}

fn live_faces(
    model: &Model,
    samples: &[f32],
    rate: u32,
    norm: Normalisation,
    sizes: &[usize],
) -> Vec<FaceFrame> {
    let mut synth =
        RealtimeSynth::new(model.clone(), rate, norm, RealtimeOptions::default()).expect("synth");
    let mut out = Vec::new();
    for block in blocks(samples, sizes) {
        synth.push(block, &mut |f: &FaceFrame| out.push(*f));
    }
    out
}

/// Speech-like audio per rate, generated once: the properties vary the block sizes.
fn audio(rate: u32, seconds: f32) -> Vec<f32> {
    use std::collections::HashMap;
    use std::sync::Mutex;
    static CACHE: OnceLock<Mutex<HashMap<u32, Vec<f32>>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = cache.lock().expect("audio cache");
    let samples = map
        .entry(rate)
        .or_insert_with(|| speech(rate, 3.0, u64::from(rate)).samples);
    samples[..((seconds * rate as f32) as usize).min(samples.len())].to_vec()
}

fn block_sizes() -> impl Strategy<Value = Vec<usize>> {
    prop::collection::vec(prop_oneof![0usize..4, 1usize..300, 100usize..4096], 1..12)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// With the batch means and threshold, streaming emits exactly the batch features.
    #[test]
    fn front_end_streaming_equals_batch(
        sizes in block_sizes(),
        rate in prop::sample::select(vec![8_000u32, 16_000, 44_100, 48_000]),
    ) {
        let model = model();
        let samples = audio(rate, 1.5);
        let batch = analyse(&samples, rate, &model.frontend).expect("analyse");
        let norm = fixed_from_batch(model, &samples, rate);
        let mut front = StreamingFrontEnd::new(rate, &model.frontend, norm).expect("front end");
        let mut frames: Vec<StreamFrame> = Vec::new();
        for block in blocks(&samples, &sizes) {
            front.push(block, &mut |f: &StreamFrame| frames.push(*f));
        }
        front.finish(&mut |f: &StreamFrame| frames.push(*f));
        prop_assert_eq!(frames.len(), batch.features.len());
        for (k, f) in frames.iter().enumerate() {
            prop_assert_eq!(f.index, k as u64);
            prop_assert_eq!(f.features, batch.features[k], "frame {}", k);
            prop_assert_eq!(f.voiced, batch.voiced[k], "frame {}", k);
        }
    }

    /// The live decoder gives the same faces from audio in any blocks as from a batch analysis
    /// fed frame by frame.
    #[test]
    fn realtime_decoder_streaming_equals_batch(
        sizes in block_sizes(),
    ) {
        let model = model();
        let rate = 16_000;
        let samples = audio(rate, 3.0);
        let batch = analyse(&samples, rate, &model.frontend).expect("analyse");
        let mut decoder = RealtimeDecoder::new(model, RealtimeOptions::default());
        let from_batch: Vec<FaceFrame> = batch
            .features
            .iter()
            .enumerate()
            .filter_map(|(k, features)| {
                let frame = StreamFrame {
                    index: k as u64,
                    features: *features,
                    log_energy: batch.raw[k][0],
                    voiced: batch.voiced[k],
                    calibrating: false,
                    muted: false,
                    preview: false,
                };
                decoder.push(model, &frame)
            })
            .collect();
        let norm = fixed_from_batch(model, &samples, rate);
        let streamed = live_faces(model, &samples, rate, norm, &sizes);
        // Streaming holds back the frames whose delta window is not complete yet.
        prop_assert!(from_batch.len() - streamed.len() <= 1);
        prop_assert_eq!(&from_batch[..streamed.len()], &streamed[..]);
    }

    /// With adaptive means (the default live setting) the faces do not depend on block sizes.
    #[test]
    fn realtime_faces_do_not_depend_on_block_sizes(
        sizes in block_sizes(),
    ) {
        let model = model();
        let rate = 48_000;
        let samples = audio(rate, 3.0);
        let reference = run_realtime(
            model, &samples, rate, realtime::adaptive(), RealtimeOptions::default(),
        ).expect("run_realtime");
        let streamed = live_faces(model, &samples, rate, realtime::adaptive(), &sizes);
        prop_assert!(reference.len() >= streamed.len());
        prop_assert!(reference.len() - streamed.len() <= 1);
        prop_assert_eq!(&reference[..streamed.len()], &streamed[..]);
    }
}
