//! Training on a small synthetic corpus written by the test itself, the model file round trip,
//! and the decoders' behaviour on the trained model.
#![cfg(not(target_arch = "wasm32"))]

use lipsync_hmm::corpus::{load_all, open_corpus, Split};
use lipsync_hmm::decoding::{
    run_realtime, run_realtime_with_features, synthesize, DecodeSettings, RealtimeOptions,
    SearchKind, Source,
};
use lipsync_hmm::face::{FaceShape, SHAPE_POINT_IDS};
use lipsync_hmm::features::Normalisation;
use lipsync_hmm::model::{from_bytes, to_bytes, Model, ModelError, FORMAT_VERSION};
use lipsync_hmm::refine::{refine_shapes, RefineContext};
use lipsync_hmm::smoothing::SmoothingSettings;
use lipsync_hmm::training::{
    train, AugmentSettings, FitClips, RefineSettings, SilentProgress, TrainSettings,
};
use std::f32::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const RATE: u32 = 16_000;

/// A mouth as two ellipses (outer and inner lip) and a jaw arc, opening `open` and width `width`.
fn mouth(open: f32, width: f32) -> FaceShape {
    let mut s = FaceShape::default();
    let mut set = |id: u8, x: f32, y: f32| {
        let slot = SHAPE_POINT_IDS.iter().position(|&p| p == id).unwrap();
        s.xy[2 * slot] = x;
        s.xy[2 * slot + 1] = y;
    };
    for k in 0..12u8 {
        // 48 = left corner, 51 = top middle, 54 = right corner, 57 = bottom middle.
        let a = PI * k as f32 / 6.0;
        let top = k <= 6;
        let ry = if top { 0.08 } else { 0.1 + open };
        set(48 + k, -width / 2.0 * a.cos(), -ry * a.sin());
    }
    for k in 0..8u8 {
        let a = PI * k as f32 / 4.0;
        let top = k <= 4;
        let ry = if top { 0.01 } else { 0.01 + open };
        set(60 + k, -width * 0.4 * a.cos(), -ry * a.sin());
    }
    for k in 0..7u8 {
        let a = PI * (k as f32 + 1.0) / 8.0;
        set(5 + k, -0.5 * a.cos(), 0.35 + open * 0.6 + 0.2 * a.sin());
    }
    s
}

struct Vowel {
    f1: f32,
    f2: f32,
    open: f32,
    width: f32,
}

const VOWELS: [Vowel; 4] = [
    Vowel {
        f1: 800.0,
        f2: 1200.0,
        open: 0.20,
        width: 0.55,
    },
    Vowel {
        f1: 300.0,
        f2: 2300.0,
        open: 0.04,
        width: 0.62,
    },
    Vowel {
        f1: 350.0,
        f2: 800.0,
        open: 0.08,
        width: 0.40,
    },
    Vowel {
        f1: 550.0,
        f2: 1800.0,
        open: 0.12,
        width: 0.58,
    },
];

/// A clip: silence, a few "syllables" (harmonic tone shaped by two formant resonances), silence.
/// Returns the samples and one face per 40 ms.
fn clip_signal(seed: u32) -> (Vec<f32>, Vec<FaceShape>) {
    let faces = 75;
    let mut samples = vec![0.0f32; faces * RATE as usize / 25];
    let mut shapes = vec![mouth(0.0, 0.5); faces];
    let mut lcg = seed.wrapping_mul(2654435761).wrapping_add(12345);
    let mut next = || {
        lcg = lcg.wrapping_mul(1664525).wrapping_add(1013904223);
        (lcg >> 8) as f32 / (1u32 << 24) as f32
    };
    let mut frame = 10;
    while frame < faces - 12 {
        let v = &VOWELS[(next() * 4.0) as usize % 4];
        let len = 4 + (next() * 5.0) as usize;
        let f0 = 110.0 + 40.0 * next();
        for s in &mut shapes[frame..frame + len] {
            *s = mouth(v.open, v.width);
        }
        let a = frame * RATE as usize / 25;
        let b = (frame + len) * RATE as usize / 25;
        for (i, s) in samples[a..b].iter_mut().enumerate() {
            let t = i as f32 / RATE as f32;
            let mut x = 0.0;
            for h in 1..30 {
                let f = f0 * h as f32;
                let g1 = 1.0 / (1.0 + ((f - v.f1) / 120.0).powi(2));
                let g2 = 0.6 / (1.0 + ((f - v.f2) / 180.0).powi(2));
                x += (g1 + g2) * (2.0 * PI * f * t).sin();
            }
            *s = 0.2 * x * (v.open * 2.0 + 0.3);
        }
        frame += len + 1 + (next() * 3.0) as usize;
    }
    // A little noise everywhere so silence is not digital zero.
    for s in samples.iter_mut() {
        *s += (next() - 0.5) * 1e-3;
    }
    (samples, shapes)
}

fn write_corpus(dir: &Path, clips: u32) {
    std::fs::create_dir_all(dir).unwrap();
    let mut index = String::from("id,speaker,language,text,seconds,split\n");
    for c in 0..clips {
        let id = format!("syn{c:03}");
        let (samples, shapes) = clip_signal(c);
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: RATE,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::create(dir.join(format!("{id}.wav")), spec).unwrap();
        for s in &samples {
            w.write_sample((s.clamp(-1.0, 1.0) * 32767.0) as i16)
                .unwrap();
        }
        w.finalize().unwrap();
        let mut csv = String::from("frame");
        for id in SHAPE_POINT_IDS {
            let _ = write!(csv, ",x{id},y{id}");
        }
        csv.push('\n');
        for (k, s) in shapes.iter().enumerate() {
            let _ = write!(csv, "{k}");
            for v in s.xy {
                let _ = write!(csv, ",{v:.5}");
            }
            csv.push('\n');
        }
        std::fs::write(dir.join(format!("{id}.csv")), csv).unwrap();
        let split = if c % 5 == 4 { "test" } else { "train" };
        let _ = writeln!(
            index,
            "{id},synthetic,en,tones,{:.3},{split}",
            samples.len() as f32 / RATE as f32
        );
    }
    std::fs::write(dir.join("index.csv"), index).unwrap();
}

fn settings() -> TrainSettings {
    TrainSettings {
        codebook_sizes: [8; 5],
        face_states: 6,
        sequences: 12,
        cluster_windows: 400,
        min_windows: 5,
        max_windows: 40,
        ..TrainSettings::default()
    }
}

struct Fixture {
    dir: PathBuf,
    model: Model,
    bytes: Vec<u8>,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir =
            std::env::temp_dir().join(format!("lipsync-training-fixture-{}", std::process::id()));
        write_corpus(&dir, 25);
        let corpus = open_corpus(&dir).unwrap();
        let clips = load_all(&corpus, Some(Split::Train), |_, _| {}).unwrap();
        let (model, summary) = train(&clips, "synthetic", &settings(), &SilentProgress).unwrap();
        assert_eq!(summary.clips, 20);
        assert!(summary.windows > 100, "{summary:?}");
        let bytes = to_bytes(&model, true).unwrap();
        Fixture { dir, model, bytes }
    })
}

#[test]
fn trained_model_has_the_requested_shape_and_loads_back() {
    let f = fixture();
    assert_eq!(f.model.states.len(), 6);
    assert_eq!(f.model.sequences.len(), 12);
    assert!(f.model.codebooks.iter().all(|c| c.len() == 8));
    // Exact tables round-trip bit for bit.
    let exact = to_bytes(&f.model, false).unwrap();
    assert_eq!(from_bytes(&exact).unwrap(), f.model);
    // 8-bit tables round-trip to within one quantisation step.
    let q = from_bytes(&f.bytes).unwrap();
    for (a, b) in q.units.groups.iter().zip(&f.model.units.groups) {
        let lowest = b.log_emit.iter().copied().fold(0.0f32, f32::min);
        let step = -lowest / 255.0;
        assert!(a
            .log_emit
            .iter()
            .zip(&b.log_emit)
            .all(|(x, y)| (x - y).abs() <= step * 0.51 + 1e-6));
    }
    assert_eq!(
        to_bytes(&q, true).unwrap(),
        f.bytes,
        "quantising twice changes nothing"
    );
}

#[test]
fn training_is_deterministic() {
    let f = fixture();
    let corpus = open_corpus(&f.dir).unwrap();
    let clips = load_all(&corpus, Some(Split::Train), |_, _| {}).unwrap();
    let (again, _) = train(&clips, "synthetic", &settings(), &SilentProgress).unwrap();
    assert_eq!(to_bytes(&again, true).unwrap(), f.bytes);
}

#[test]
fn augmented_training_is_reproducible_from_its_seed_and_recorded_in_the_model() {
    let f = fixture();
    let corpus = open_corpus(&f.dir).unwrap();
    let clips = load_all(&corpus, Some(Split::Train), |_, _| {}).unwrap();
    let augmented = |seed: u64| TrainSettings {
        augment: Some(AugmentSettings {
            copies: 1,
            seed,
            ..AugmentSettings::default()
        }),
        ..settings()
    };
    let (model, summary) = train(&clips, "synthetic", &augmented(5), &SilentProgress).unwrap();
    assert_eq!(summary.clips, 2 * clips.len());
    let bytes = to_bytes(&model, true).unwrap();
    let (again, _) = train(&clips, "synthetic", &augmented(5), &SilentProgress).unwrap();
    assert_eq!(to_bytes(&again, true).unwrap(), bytes);
    let (other, _) = train(&clips, "synthetic", &augmented(6), &SilentProgress).unwrap();
    assert_ne!(to_bytes(&other, true).unwrap(), bytes);
    assert_ne!(bytes, f.bytes);
    // The recipe travels with the model.
    let loaded = from_bytes(&bytes).unwrap();
    let stored: TrainSettings = serde_json::from_str(&loaded.provenance.settings_json).unwrap();
    assert_eq!(stored.augment, augmented(5).augment);
    assert!(
        loaded.provenance.corpus.contains("1 augmented copies"),
        "{}",
        loaded.provenance.corpus
    );
}

#[test]
fn the_parts_fitted_on_the_originals_ignore_the_augmented_copies() {
    let f = fixture();
    let corpus = open_corpus(&f.dir).unwrap();
    let clips = load_all(&corpus, Some(Split::Train), |_, _| {}).unwrap();
    let augmented = |a: AugmentSettings| TrainSettings {
        augment: Some(AugmentSettings { copies: 1, ..a }),
        ..settings()
    };
    // By default the codebooks come from the originals: the same as without augmentation;
    // the stream priors (like the real-time fits) learn from the copies too.
    let (model, _) = train(
        &clips,
        "synthetic",
        &augmented(AugmentSettings::default()),
        &SilentProgress,
    )
    .unwrap();
    assert_eq!(model.codebooks, f.model.codebooks);
    assert_ne!(model.priors, f.model.priors);
    let swapped = AugmentSettings::default()
        .fit_on_originals(&["live", "priors"])
        .unwrap();
    assert_eq!(swapped.codebooks_from, FitClips::All);
    let (live, _) = train(&clips, "synthetic", &augmented(swapped), &SilentProgress).unwrap();
    assert_eq!(live.priors, f.model.priors);
    assert_ne!(live.codebooks, f.model.codebooks);
    assert!(AugmentSettings::default()
        .fit_on_originals(&["refiners"])
        .is_err());
}

#[test]
fn damaged_model_files_give_clear_errors() {
    let f = fixture();
    let b = &f.bytes;
    assert_eq!(
        from_bytes(&b[..b.len() / 2]),
        Err(ModelError::Truncated {
            expected: b.len(),
            actual: b.len() / 2
        })
    );
    let mut corrupt = b.clone();
    corrupt[b.len() / 3] ^= 0x55;
    assert!(matches!(
        from_bytes(&corrupt),
        Err(ModelError::Corrupted { .. })
    ));
    let mut newer = b.clone();
    newer[4..6].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    let err = from_bytes(&newer).unwrap_err();
    assert!(err.to_string().contains("newer"), "{err}");
    assert_eq!(from_bytes(b"RIFF....WAVEfmt "), Err(ModelError::NotAModel));
    assert_eq!(from_bytes(&[]), Err(ModelError::NotAModel));
}

fn test_clip() -> (Vec<f32>, Vec<FaceShape>) {
    clip_signal(1004)
}

#[test]
fn offline_synthesis_follows_the_mouth_and_closes_it_in_silence() {
    let f = fixture();
    let (samples, truth) = test_clip();
    for search in [SearchKind::Paper, SearchKind::Exact] {
        let decode = DecodeSettings {
            search,
            ..DecodeSettings::default()
        };
        let track = synthesize(
            &f.model,
            &samples,
            RATE,
            &decode,
            &SmoothingSettings::default(),
        )
        .unwrap();
        assert_eq!(track.frames.len(), truth.len());
        assert_eq!(track.frames[0].source, Source::Silence);
        assert_eq!(track.frames[0].shape, f.model.silence_shape);
        let ph: Vec<f64> = track
            .frames
            .iter()
            .map(|x| x.shape.lip_height() as f64)
            .collect();
        let th: Vec<f64> = truth.iter().map(|x| x.lip_height() as f64).collect();
        let r = lipsync_hmm::eval::pearson(&ph, &th);
        assert!(r > 0.7, "{search:?}: lip-height r = {r}");
        // PrevS/PrevT are carried correctly (the paper's swapped assignment is fixed): a sequence
        // frame past position 0 always follows the previous position of the same sequence.
        let unsmoothed = DecodeSettings {
            soft_temperature: None,
            ..decode
        };
        let hard = synthesize(
            &f.model,
            &samples,
            RATE,
            &unsmoothed,
            &SmoothingSettings::off(),
        )
        .unwrap();
        for w in hard.frames.windows(2) {
            if let Source::Sequence { sequence, position } = w[1].source {
                if position > 0 {
                    assert_eq!(
                        w[0].source,
                        Source::Sequence {
                            sequence,
                            position: position - 1
                        }
                    );
                }
            }
        }
    }
}

#[test]
fn exact_search_scores_at_least_as_well_as_the_paper_search() {
    let f = fixture();
    let (samples, _) = test_clip();
    let score = |search| {
        let d = DecodeSettings {
            search,
            soft_temperature: None,
            ..DecodeSettings::default()
        };
        let t = synthesize(&f.model, &samples, RATE, &d, &SmoothingSettings::off()).unwrap();
        t.frames.iter().map(|x| x.log_prob as f64).sum::<f64>()
    };
    let (paper, exact) = (score(SearchKind::Paper), score(SearchKind::Exact));
    assert!(exact >= paper - 1e-3, "exact {exact} < paper {paper}");
}

#[test]
fn realtime_gives_25_faces_per_second_whatever_the_block_size() {
    let f = fixture();
    let (samples, truth) = test_clip();
    let run =
        |norm| run_realtime(&f.model, &samples, RATE, norm, RealtimeOptions::default()).unwrap();
    let frames = run(lipsync_hmm::decoding::realtime::adaptive());
    assert_eq!(frames.len(), truth.len());
    assert!(frames.iter().enumerate().all(|(i, x)| x.index == i as u64));
    // Same faces for odd block sizes.
    let mut synth = lipsync_hmm::decoding::RealtimeSynth::new(
        f.model.clone(),
        RATE,
        lipsync_hmm::decoding::realtime::adaptive(),
        RealtimeOptions::default(),
    )
    .unwrap();
    let mut odd = Vec::new();
    for block in samples.chunks(37) {
        synth.push(block, &mut |x| odd.push(*x));
    }
    let n = odd.len().min(frames.len());
    assert!(n + 3 >= frames.len());
    assert_eq!(&odd[..n], &frames[..n]);
    // The paper's calibration waits: its period shows the closed mouth.
    let waiting = run(Normalisation::WaitingCalibration { seconds: 1.0 });
    assert_eq!(waiting.len(), truth.len());
    assert!(
        waiting[..25].iter().all(|x| x.source == Source::Silence),
        "a waiting calibration shows the closed mouth"
    );
    // The default calibration decodes meanwhile, from the model's stream priors.
    let calibrated = run(Normalisation::Calibrate { seconds: 1.0 });
    assert_eq!(calibrated.len(), truth.len());
    assert!(
        calibrated[..25].iter().any(|x| x.source != Source::Silence),
        "the calibration period already decodes speech"
    );
}

fn refined_model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(|| {
        let f = fixture();
        let corpus = open_corpus(&f.dir).unwrap();
        let clips = load_all(&corpus, Some(Split::Train), |_, _| {}).unwrap();
        let context = |future: u8| RefineContext {
            features_past: 4,
            features_future: future,
            decoded_past: 2,
            decoded_future: future.min(2),
        };
        let refine = RefineSettings {
            offline: context(4),
            realtime: context(0),
            components: 8,
            realtime_components: 6,
            lambda: 10.0,
        };
        let settings = TrainSettings {
            refine: Some(refine),
            ..settings()
        };
        train(&clips, "synthetic", &settings, &SilentProgress)
            .unwrap()
            .0
    })
}

fn rmse(a: &[FaceShape], b: &[FaceShape]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    let sq: f64 = a.iter().zip(b).map(|(x, y)| x.distance_sq(y) as f64).sum();
    (sq / n as f64).sqrt()
}

#[test]
fn refiners_bring_the_faces_closer_to_the_truth_and_round_trip() {
    let model = refined_model();
    assert!(model.refiners.offline.is_some() && model.refiners.realtime.is_some());
    // The refiners change nothing else: the HMM part equals the paper-settings model.
    let plain = &fixture().model;
    assert_eq!(model.units, plain.units);
    assert_eq!(model.sequences, plain.sequences);
    assert_eq!(
        from_bytes(&to_bytes(model, true).unwrap())
            .unwrap()
            .refiners,
        model.refiners
    );
    let (samples, truth) = test_clip();
    let run = |refine: bool| {
        let decode = DecodeSettings {
            refine,
            ..DecodeSettings::recommended()
        };
        let t = synthesize(
            model,
            &samples,
            RATE,
            &decode,
            &SmoothingSettings::default(),
        )
        .unwrap();
        t.frames.iter().map(|f| f.shape).collect::<Vec<_>>()
    };
    let (before, after) = (run(false), run(true));
    assert_eq!(before.len(), truth.len());
    let (e0, e1) = (rmse(&before, &truth), rmse(&after, &truth));
    assert!(e1 < e0, "landmark RMSE {e0:.4} unrefined, {e1:.4} refined");
    let heights = |s: &[FaceShape]| s.iter().map(|x| x.lip_height() as f64).collect::<Vec<_>>();
    let r = lipsync_hmm::eval::pearson(&heights(&after), &heights(&truth));
    assert!(r > 0.7, "refined lip-height r = {r}");
}

#[test]
fn the_streaming_refiner_equals_the_refiner_over_the_whole_track() {
    let model = refined_model();
    let (samples, _) = test_clip();
    let norm = Normalisation::Calibrate { seconds: 1.0 };
    let options = |refine: bool| RealtimeOptions {
        refine,
        ..RealtimeOptions::live()
    };
    let plain =
        run_realtime_with_features(model, &samples, RATE, norm.clone(), options(false)).unwrap();
    let live = run_realtime(model, &samples, RATE, norm, options(true)).unwrap();
    let shapes: Vec<FaceShape> = plain.iter().map(|(f, _)| f.shape).collect();
    let features: Vec<_> = plain.iter().map(|(_, x)| *x).collect();
    let sources: Vec<Source> = plain.iter().map(|(f, _)| f.source).collect();
    let batch = refine_shapes(
        model.refiners.realtime.as_ref().unwrap(),
        &features,
        &shapes,
        &sources,
    );
    assert_eq!(live.len(), batch.len());
    for (j, (a, b)) in live.iter().zip(&batch).enumerate() {
        assert_eq!(a.shape, *b, "face {j}");
        assert_eq!(
            a.source, plain[j].0.source,
            "face {j}: the refiner keeps the source"
        );
    }
    assert!(live
        .iter()
        .zip(&plain)
        .any(|(a, (b, _))| a.shape != b.shape));
}

#[test]
fn the_current_version_keeps_the_priors_and_the_default_model_is_current() {
    // Older versions (1-4) are read by `model::format`'s own tests, which can write them.
    let f = fixture();
    assert_eq!(f.model.refiners, Default::default());
    assert!(
        f.model.priors.is_some(),
        "training computes the stream priors"
    );
    // The current version keeps the priors, with their variances.
    assert_eq!(from_bytes(&f.bytes).unwrap().priors, f.model.priors);
    // The committed default model is written by this version, with mean normalisation only
    // and the priors' variances of its training voice.
    let default = include_bytes!("../models/default.lsm");
    assert_eq!(u16::from_le_bytes([default[4], default[5]]), FORMAT_VERSION);
    let model = from_bytes(default).expect("the default model loads");
    assert!(!model.frontend.normalise_variance);
    let variances = model.priors.expect("priors").variances;
    assert!(variances.iter().all(|&v| v > 0.0), "{variances:?}");
}

#[test]
fn a_variance_normalised_model_trains_and_round_trips() {
    let f = fixture();
    let corpus = open_corpus(&f.dir).unwrap();
    let clips = load_all(&corpus, Some(Split::Train), |_, _| {}).unwrap();
    let mut s = settings();
    s.frontend.normalise_variance = true;
    let (model, _) = train(&clips, "synthetic", &s, &SilentProgress).unwrap();
    assert!(model.frontend.normalise_variance);
    let priors = model.priors.clone().expect("priors");
    // The clips' voiced spread of log energy and c1, not the ones a version-3 file reads as.
    assert!(
        priors.variances.iter().all(|&v| v > 0.0 && v != 1.0),
        "{priors:?}"
    );
    let bytes = to_bytes(&model, false).unwrap();
    assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), FORMAT_VERSION);
    assert_eq!(from_bytes(&bytes).unwrap(), model);
}

#[test]
fn a_refiner_of_the_wrong_size_is_refused() {
    let mut model = refined_model().clone();
    if let Some(r) = &mut model.refiners.offline {
        r.weights.pop();
    }
    let err = to_bytes(&model, true).unwrap_err();
    assert!(matches!(err, ModelError::Inconsistent(_)), "{err}");
    assert!(err.to_string().contains("refiner weights"), "{err}");
    let mut model = refined_model().clone();
    if let (Some(r), Some(o)) = (
        &mut model.refiners.realtime,
        refined_model().refiners.offline.clone(),
    ) {
        *r = o;
    }
    let err = to_bytes(&model, true).unwrap_err();
    assert!(err.to_string().contains("future"), "{err}");
    // More components than a shape has coordinates.
    let mut model = refined_model().clone();
    if let Some(r) = &mut model.refiners.offline {
        let k = 55;
        r.basis = vec![0.0; k * 54];
        r.silence_residual = vec![0.0; k];
        r.weights = vec![0.0; k * (r.context.inputs(k) + 1)];
    }
    let err = to_bytes(&model, true).unwrap_err();
    assert!(err.to_string().contains("components"), "{err}");
}
