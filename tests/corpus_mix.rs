//! Training on two corpora at once: the second corpus's faces are mapped onto the first one's
//! (neutral mouth and scale per corpus, estimated from the data), the maps are recorded in the
//! model, and the mixed training is reproducible.
#![cfg(not(target_arch = "wasm32"))]

use lipsync_hmm::audio::Audio;
use lipsync_hmm::corpus::{Clip, ClipInfo, Split};
use lipsync_hmm::face::{slot_of, FaceShape};
use lipsync_hmm::model::{from_bytes, to_bytes, Model};
use lipsync_hmm::training::mix::{face_maps, weighted_selection};
use lipsync_hmm::training::{
    prepare_clip, train, train_mix, FaceMap, FaceScale, MixPart, SilentProgress, TrainSettings,
};
use std::f32::consts::TAU;

const RATE: u32 = 16_000;
const FACES: usize = 60;

/// Vowels as (formant Hz, mouth opening, mouth width change).
const VOWELS: [(f32, f32, f32); 3] = [(700.0, 0.18, 0.0), (320.0, 0.03, 0.08), (450.0, 0.09, -0.1)];

/// A resting mouth: outer lip 48-59 and inner lip 60-67 on ellipses, jaw 5-11 on an arc below.
fn rest() -> FaceShape {
    let mut s = FaceShape::default();
    let mut put = |id: u8, x: f32, y: f32| {
        let k = slot_of(id).expect("an animated point");
        s.xy[2 * k] = x;
        s.xy[2 * k + 1] = y;
    };
    for k in 0..12u8 {
        let a = TAU * f32::from(k) / 12.0;
        put(48 + k, -0.27 * a.cos(), 0.9 - 0.07 * a.sin());
    }
    for k in 0..8u8 {
        let a = TAU * f32::from(k) / 8.0;
        put(60 + k, -0.2 * a.cos(), 0.9 - 0.005 * a.sin());
    }
    for k in 0..7u8 {
        let a = TAU * (f32::from(k) + 1.0) / 16.0;
        put(5 + k, -0.55 * a.cos(), 1.25 + 0.2 * a.sin());
    }
    s
}

/// The rest mouth opened by `open` (lower lip and jaw down) and widened by `wider`.
fn articulated(open: f32, wider: f32) -> FaceShape {
    let mut s = rest();
    for id in [55u8, 56, 57, 58, 59, 65, 66, 67] {
        let k = slot_of(id).expect("a lower-lip point");
        s.xy[2 * k + 1] += open;
    }
    for id in 5u8..=11 {
        let k = slot_of(id).expect("a jaw point");
        s.xy[2 * k + 1] += 0.6 * open;
    }
    for id in [48u8, 54, 60, 64] {
        let k = slot_of(id).expect("a corner");
        let side = s.xy[2 * k].signum();
        s.xy[2 * k] += side * wider / 2.0;
    }
    s
}

/// One clip: syllables of harmonic buzz through one formant, the mouth following the vowel, and
/// the head (faces and nose) shifted by a per-clip offset.
fn clip(id: &str, seed: u32) -> Clip {
    let per_face = RATE as usize / 25;
    let mut samples = vec![0.0f32; FACES * per_face];
    let mut faces = vec![rest(); FACES];
    let mut state = seed.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let mut draw = move || {
        state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        f32::from((state >> 16) as u16) / 65_536.0
    };
    let mut face = 6;
    while face + 8 < FACES {
        let (formant, open, wider) = VOWELS[(draw() * 3.0) as usize % 3];
        let len = 3 + (draw() * 4.0) as usize;
        let f0 = 100.0 + 50.0 * draw();
        faces[face..face + len].fill(articulated(open, wider));
        for (i, s) in samples[face * per_face..(face + len) * per_face]
            .iter_mut()
            .enumerate()
        {
            let t = i as f32 / RATE as f32;
            *s = (1..24)
                .map(|h| {
                    let f = f0 * h as f32;
                    (TAU * f * t).sin() / (1.0 + ((f - formant) / 140.0).powi(2))
                })
                .sum::<f32>()
                * (0.1 + open);
        }
        face += len + 1 + (draw() * 2.0) as usize;
    }
    for s in &mut samples {
        *s += (draw() - 0.5) * 2e-3;
    }
    let (hx, hy) = (0.05 * (draw() - 0.5), 0.05 * (draw() - 0.5));
    for f in &mut faces {
        f.translate(hx, hy);
    }
    Clip {
        info: ClipInfo {
            id: id.into(),
            speaker: "a".into(),
            language: "en".into(),
            text: String::new(),
            seconds: samples.len() as f32 / RATE as f32,
            split: Split::Train,
        },
        audio: Audio {
            samples,
            sample_rate: RATE,
        },
        found: vec![true; FACES],
        nose_tip: Some(vec![(hx, 0.45 + hy); FACES]),
        faces,
    }
}

/// Corpus A's clip with every point (nose too) moved as `x -> 0.6 x + 0.1`, `y -> 1.3 y - 0.05`:
/// a narrower, taller mouth elsewhere in the picture, saying the same thing.
fn other_face(c: &Clip) -> Clip {
    let mut out = c.clone();
    out.info.id = format!("b-{}", c.info.id);
    out.info.speaker = "b".into();
    for f in &mut out.faces {
        for p in f.xy.chunks_exact_mut(2) {
            p[0] = 0.6 * p[0] + 0.1;
            p[1] = 1.3 * p[1] - 0.05;
        }
    }
    if let Some(nose) = &mut out.nose_tip {
        for p in nose {
            *p = (0.6 * p.0 + 0.1, 1.3 * p.1 - 0.05);
        }
    }
    out
}

fn settings() -> TrainSettings {
    TrainSettings {
        codebook_sizes: [8; 5],
        face_states: 6,
        sequences: 10,
        cluster_windows: 300,
        min_windows: 5,
        max_windows: 30,
        ..TrainSettings::default()
    }
}

fn corpus_a() -> Vec<Clip> {
    (0..12).map(|k| clip(&format!("a{k:02}"), k)).collect()
}

fn parts(a: usize, b: usize) -> [MixPart; 2] {
    [
        MixPart {
            name: "a".into(),
            weight: 1.0,
            available: a,
        },
        MixPart {
            name: "b".into(),
            weight: 1.0,
            available: b,
        },
    ]
}

fn mixed(a: &[Clip], b: &[Clip]) -> (Vec<Clip>, Vec<usize>) {
    let clips: Vec<Clip> = a.iter().chain(b).cloned().collect();
    let origin = [vec![0; a.len()], vec![1; b.len()]].concat();
    (clips, origin)
}

fn recorded_maps(model: &Model) -> Vec<FaceMap> {
    let stored: TrainSettings =
        serde_json::from_str(&model.provenance.settings_json).expect("stored settings parse");
    stored.face_maps
}

#[test]
fn a_scaled_and_shifted_face_maps_back_onto_the_first_corpus() {
    let a = corpus_a();
    let b: Vec<Clip> = a.iter().map(other_face).collect();
    let (clips, origin) = mixed(&a, &b);
    let s = settings();
    let prepared: Vec<_> = clips
        .iter()
        .map(|c| prepare_clip(c, &s).expect("prepared"))
        .collect();
    let maps = face_maps(
        &prepared,
        &origin,
        &parts(a.len(), b.len()),
        FaceScale::Axes,
    );
    assert!(maps[0].is_identity());
    // The jaw never moves sideways here: that scale stays 1 rather than a ratio of rounding.
    let [lx, ly, jx, jy] = maps[1].scale;
    for (got, want) in [(lx, 1.0 / 0.6), (ly, 1.0 / 1.3), (jx, 1.0), (jy, 1.0 / 1.3)] {
        assert!((got - want).abs() < 1e-3, "scale {got}, expected {want}");
    }
    let n = a.len();
    let mut worst = 0.0f32;
    for k in 0..n {
        for (fa, fb) in prepared[k].faces.iter().zip(&prepared[n + k].faces) {
            let mapped = maps[1].apply(fb);
            for (x, y) in mapped.xy.iter().zip(&fa.xy) {
                worst = worst.max((x - y).abs());
            }
        }
    }
    assert!(
        worst < 1e-4,
        "a mapped face is {worst} eye-corner units off"
    );
}

#[test]
fn mixed_training_keeps_the_first_corpus_face_and_is_reproducible() {
    let a = corpus_a();
    let b: Vec<Clip> = a.iter().map(other_face).collect();
    let (clips, origin) = mixed(&a, &b);
    let s = settings();
    let p = parts(a.len(), b.len());
    let (model, summary) = train_mix(&clips, &origin, &p, &s, &SilentProgress).expect("trains");
    assert_eq!(summary.clips, 2 * a.len());
    let bytes = to_bytes(&model, true).expect("serialises");
    let (again, _) = train_mix(&clips, &origin, &p, &s, &SilentProgress).expect("trains");
    assert_eq!(to_bytes(&again, true).expect("serialises"), bytes);

    // Every face the model shows lies in corpus A's face: A's mouths are 0.44-0.62 wide, B's
    // raw ones 0.6 times that (0.26-0.37), so an unmapped B state would be far narrower.
    let loaded = from_bytes(&bytes).expect("loads");
    for st in &loaded.states {
        assert!(
            (0.43..=0.63).contains(&st.lip_width()),
            "state lip width {}",
            st.lip_width()
        );
    }
    let rest_width = rest().lip_width();
    assert!((loaded.silence_shape.lip_width() - rest_width).abs() < 1e-3);
    assert!(loaded.silence_shape.lip_height().abs() < 0.02);

    // The maps travel with the model and the text says what was mixed.
    let maps = recorded_maps(&loaded);
    assert_eq!(maps.len(), 2);
    assert_eq!(
        (maps[0].corpus.as_str(), maps[1].corpus.as_str()),
        ("a", "b")
    );
    assert!(maps[0].is_identity() && !maps[1].is_identity());
    assert_eq!(loaded.provenance.corpus, "a (12 clips) + b (12 clips)");
}

#[test]
fn one_corpus_records_no_map_and_trains_as_before() {
    let a = corpus_a();
    let s = settings();
    let (alone, _) = train(&a, "a", &s, &SilentProgress).expect("trains");
    let (as_mix, _) = train_mix(
        &a,
        &vec![0; a.len()],
        &parts(a.len(), 0)[..1],
        &s,
        &SilentProgress,
    )
    .expect("trains");
    assert_eq!(
        to_bytes(&alone, true).expect("serialises"),
        to_bytes(&as_mix, true).expect("serialises")
    );
    assert!(recorded_maps(&alone).is_empty());
    assert!(!alone.provenance.settings_json.contains("face_maps"));
}

#[test]
fn a_weight_trains_on_its_share_and_a_stored_map_is_not_an_input() {
    let a = corpus_a();
    let b: Vec<Clip> = a.iter().map(other_face).collect();
    let half = weighted_selection(b.len(), 0.5);
    let b_half: Vec<Clip> = half.iter().map(|&i| b[i].clone()).collect();
    let (clips, origin) = mixed(&a, &b_half);
    let mut p = parts(a.len(), b.len());
    p[1].weight = 0.5;
    let s = settings();
    let (model, summary) = train_mix(&clips, &origin, &p, &s, &SilentProgress).expect("trains");
    assert_eq!(summary.clips, a.len() + 6);
    assert_eq!(
        model.provenance.corpus,
        "a (12 clips) + b (6 of 12 clips, weight 0.5)"
    );
    let maps = recorded_maps(&model);
    assert_eq!((maps[1].weight, maps[1].clips), (0.5, 6));

    // Feeding the recorded settings back would silently drop the estimate: refused instead.
    let stored: TrainSettings =
        serde_json::from_str(&model.provenance.settings_json).expect("stored settings parse");
    let err = train(&a, "a", &stored, &SilentProgress).expect_err("refused");
    assert!(err.to_string().contains("face_maps"), "{err}");
    // Corpus labels must fit the clips.
    let err = train_mix(&clips, &origin[1..], &p, &s, &SilentProgress).expect_err("refused");
    assert!(err.to_string().contains("corpus labels"), "{err}");
}
