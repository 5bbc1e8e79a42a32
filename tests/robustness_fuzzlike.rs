//! The fuzz targets' checks (fuzz/fuzz_targets/) as property tests, so every `cargo test` runs
//! them on mutated valid inputs and random bytes: the model parser, the WAV decoder and the
//! corpus readers give an error or a sane value, never a panic.
//!
//! `cargo test --test robustness_fuzzlike -- --ignored write_fuzz_seeds` writes the seed corpora
//! of the cargo-fuzz targets into `fuzz/corpus/`.
#![cfg(not(target_arch = "wasm32"))]

mod robustness_support;

use std::path::Path;

use lipsync_hmm::audio::decode_bytes;
use lipsync_hmm::corpus::{load_clip, open_corpus, validate_corpus};
use lipsync_hmm::model::{from_bytes, to_bytes};
use proptest::prelude::*;
use robustness_support::*;

/// A mutation of a valid input: flipped bits, overwritten bytes, a cut or an insertion.
#[derive(Clone, Debug)]
enum Mutation {
    Flip { at: usize, bit: u8 },
    Set { at: usize, value: u8 },
    Cut { at: usize },
    Insert { at: usize, bytes: Vec<u8> },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, value)| Mutation::Set { at, value }),
        any::<usize>().prop_map(|at| Mutation::Cut { at }),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
    ]
}

/// Mutations hit the header more often than the body, where the decisions are made.
fn apply(input: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut out = input.to_vec();
    for m in mutations {
        if out.is_empty() {
            break;
        }
        let pick = |at: usize, len: usize| {
            if at % 3 == 0 {
                at % len.min(64)
            } else {
                at % len
            }
        };
        match m {
            Mutation::Flip { at, bit } => {
                let i = pick(*at, out.len());
                out[i] ^= 1 << bit;
            }
            Mutation::Set { at, value } => {
                let i = pick(*at, out.len());
                out[i] = *value;
            }
            Mutation::Cut { at } => out.truncate(pick(*at, out.len())),
            Mutation::Insert { at, bytes } => {
                let i = pick(*at, out.len());
                out.splice(i..i, bytes.iter().copied());
            }
        }
    }
    out
}

fn check_model(bytes: &[u8]) {
    if let Ok(model) = from_bytes(bytes) {
        let again = to_bytes(&model, false).expect("a parsed model serialises");
        assert_eq!(from_bytes(&again).as_ref(), Ok(&model));
    }
}

fn check_audio(bytes: &[u8], hint: Option<&str>) {
    if let Ok(audio) = decode_bytes(bytes, hint) {
        assert!(audio.sample_rate > 0);
        assert!(audio.samples.iter().all(|x| x.is_finite()));
    }
}

fn check_corpus(dir: &Path, index: &[u8], track: &[u8]) {
    std::fs::write(dir.join("index.csv"), index).expect("write index");
    std::fs::write(dir.join("clip00.csv"), track).expect("write track");
    let _ = validate_corpus(dir);
    if let Ok(corpus) = open_corpus(dir) {
        for info in corpus.clips.iter().take(3) {
            if let Ok(clip) = load_clip(&corpus, info) {
                assert!(clip.faces.iter().all(|f| f.is_finite()));
            }
        }
    }
}

fn seed_wavs() -> Vec<Vec<u8>> {
    let tone: Vec<f32> = (0..800).map(|i| (i as f32 * 0.07).sin() * 0.5).collect();
    vec![
        wav_i16(&tone, 16_000, 1),
        wav_i16(&tone, 8_000, 2),
        wav_f32(&tone, 44_100, 1),
    ]
}

/// The files of a valid one-clip corpus: index, track and audio bytes (made once).
fn corpus_seed() -> &'static (Vec<u8>, Vec<u8>, Vec<u8>) {
    static SEED: std::sync::OnceLock<(Vec<u8>, Vec<u8>, Vec<u8>)> = std::sync::OnceLock::new();
    SEED.get_or_init(|| {
        let dir = TempDir::new("fuzzlike-seed");
        let samples = speech(16_000, 1.0, 9).samples;
        let seconds = write_clip(dir.path(), "clip00", &samples, 16_000);
        let index = format!(
            "id,speaker,language,text,seconds,split\nclip00,s1,en,hello,{seconds:.3},train\n"
        );
        let track = std::fs::read(dir.join("clip00.csv")).expect("read track");
        let wav = std::fs::read(dir.join("clip00.wav")).expect("read wav");
        (index.into_bytes(), track, wav)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn mutated_models_never_panic(mutations in prop::collection::vec(mutation(), 1..6)) {
        check_model(&apply(tiny_model_bytes(), &mutations));
    }

    #[test]
    fn random_bytes_are_not_models(bytes in prop::collection::vec(any::<u8>(), 0..256)) {
        let mut with_magic = b"LSM\x1a".to_vec();
        with_magic.extend_from_slice(&bytes);
        check_model(&bytes);
        check_model(&with_magic);
    }

    #[test]
    fn mutated_wavs_never_panic(
        which in 0usize..3,
        mutations in prop::collection::vec(mutation(), 1..6),
        hinted in any::<bool>(),
    ) {
        let seed = &seed_wavs()[which];
        check_audio(&apply(seed, &mutations), hinted.then_some("wav"));
    }

    #[test]
    fn random_bytes_are_not_audio(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        check_audio(&bytes, Some("wav"));
        check_audio(&bytes, None);
        let mut riff = b"RIFF\x00\x00\x00\x00WAVE".to_vec();
        riff.extend_from_slice(&bytes);
        check_audio(&riff, Some("wav"));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn mutated_corpus_files_never_panic(
        index_mutations in prop::collection::vec(mutation(), 0..4),
        track_mutations in prop::collection::vec(mutation(), 0..4),
    ) {
        let dir = TempDir::new("fuzzlike-corpus");
        let (index, track, wav) = corpus_seed();
        std::fs::write(dir.join("clip00.wav"), wav).expect("write wav");
        check_corpus(dir.path(), &apply(index, &index_mutations), &apply(track, &track_mutations));
    }
}

/// Writes the cargo-fuzz seed corpora (small: a few files each) into `fuzz/corpus/`.
#[test]
#[ignore]
fn write_fuzz_seeds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let model_dir = root.join("model_parser");
    let wav_dir = root.join("wav_decoder");
    let corpus_dir = root.join("corpus_reader");
    for d in [&model_dir, &wav_dir, &corpus_dir] {
        std::fs::create_dir_all(d).expect("create seed dir");
    }
    std::fs::write(model_dir.join("tiny.lsm"), tiny_model_bytes()).expect("write");
    for (i, wav) in seed_wavs().iter().enumerate() {
        // The first byte selects the hint in the fuzz target: even = "wav", odd = none.
        let mut input = vec![(i % 2) as u8];
        input.extend_from_slice(wav);
        std::fs::write(wav_dir.join(format!("seed{i}.bin")), input).expect("write");
    }
    let dir = TempDir::new("seeds");
    let samples = speech(16_000, 1.0, 3).samples;
    let seconds = write_clip(dir.path(), "a", &samples, 16_000);
    let mut input =
        format!("id,speaker,language,text,seconds,split\na,s1,en,,{seconds:.3},train\n")
            .into_bytes();
    input.push(0);
    input.extend(std::fs::read(dir.join("a.csv")).expect("read"));
    std::fs::write(corpus_dir.join("one_clip.bin"), input).expect("write");
}
