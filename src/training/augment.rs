//! Augmented training data: pseudo-speakers, rooms, microphones and noise made from the real
//! clips, reproducibly from a seed (`lipsync train --augment`).
//!
//! Each augmented copy of a clip draws its own chain from a generator seeded by the settings'
//! seed, the copy number and the clip id, in this order: tempo, pitch (with its formants, as
//! sox `pitch`), vocal-tract length (formants alone), reverberation, microphone equaliser, band
//! limits, additive noise (white, or babble of two other training clips), level. When the
//! timing changes, the face track is resampled by the same factor, so audio and face stay in
//! step. The originals are always kept.

use crate::audio::transform::{
    apply_gain_db, babble, band_limit, change_tempo, convolve, gaussian_noise, mix_at_snr,
    room_response, seeded_rng, shift_pitch, warp_formants, Biquad,
};
use crate::audio::Audio;
use crate::corpus::Clip;
use crate::face::FaceShape;
use rand::Rng;
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How often a perturbation is applied and the range its value is drawn from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chance {
    /// Share of augmented copies that get it (0 = never, 1 = always).
    pub probability: f64,
    /// Smallest and largest value.
    pub range: [f64; 2],
}

impl Chance {
    const fn new(probability: f64, lo: f64, hi: f64) -> Self {
        Self {
            probability,
            range: [lo, hi],
        }
    }

    fn uniform(&self, rng: &mut Pcg64) -> Option<f64> {
        let hit = rng.gen::<f64>() < self.probability;
        let value = self.range[0] + (self.range[1] - self.range[0]) * rng.gen::<f64>();
        hit.then_some(value)
    }

    /// Log-uniform (for factors: 0.85 is as far below 1 as 1/0.85 above).
    fn log_uniform(&self, rng: &mut Pcg64) -> Option<f64> {
        let hit = rng.gen::<f64>() < self.probability;
        let (lo, hi) = (self.range[0].ln(), self.range[1].ln());
        let value = (lo + (hi - lo) * rng.gen::<f64>()).exp();
        hit.then_some(value)
    }
}

/// Every augmentation setting. Each perturbation is drawn independently per augmented copy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// A misspelt key in a settings file is an error, not a silent default.
#[serde(default, deny_unknown_fields)]
pub struct AugmentSettings {
    /// Augmented copies of every training clip (the originals are kept as well).
    pub copies: usize,
    /// Seed of every random choice of the augmentation.
    pub seed: u64,
    /// Tempo factor (> 1 faster), WSOLA; the face track is resampled in step.
    pub tempo: Chance,
    /// Pitch shift in cents with the formants (resampling, then WSOLA back to the duration).
    pub pitch_cents: Chance,
    /// Vocal-tract-length factor of the formants alone (> 1 a shorter tract).
    pub vtlp: Chance,
    /// Reverberation time RT60 (s) of a synthetic room.
    pub reverb_rt60: Chance,
    /// Direct-to-reverberant ratio (dB) of the room, drawn uniformly when it reverberates.
    pub reverb_drr_db: [f64; 2],
    /// Gain (dB) of each of three peaking filters at random frequencies (150-5000 Hz, Q 0.7-2).
    pub eq_gain_db: Chance,
    /// High-pass cut-off (Hz) of the microphone.
    pub low_cut_hz: Chance,
    /// Low-pass cut-off (Hz) of the microphone or channel.
    pub high_cut_hz: Chance,
    /// Signal-to-noise ratio (dB, whole clip) of additive noise.
    pub noise_snr_db: Chance,
    /// Share of the noisy copies whose noise is babble (two other training clips), not white.
    pub babble_share: f64,
    /// Level change in dB.
    pub level_db: Chance,
    /// Which clips fit the codebooks: the augmented copies move the 16 centroids per group
    /// towards noisy and warped frames, away from the clean speech they must tell apart.
    pub codebooks_from: FitClips,
    /// Which clips fit the offline refiner (after the HMMs, on the model's own decodings).
    pub offline_refiner_from: FitClips,
    /// Which clips fit what only the live path uses: the real-time refiner (with its
    /// pre-voice residual) and the provisional-face maps. The live fits calibrate an original
    /// on another original and an augmented copy on itself.
    pub live_from: FitClips,
    /// Which clips give the stream priors of a cold start (`crate::features::StreamPriors`).
    pub priors_from: FitClips,
}

/// Which training clips fit a part of the model that is estimated after augmentation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitClips {
    /// The originals and their augmented copies.
    #[default]
    All,
    /// The original clips only.
    Originals,
}

impl FitClips {
    /// How many of the leading `total` training clips (the originals first, `originals` of
    /// them, then the copies) this choice keeps.
    pub fn count(self, originals: usize, total: usize) -> usize {
        match self {
            Self::All => total,
            Self::Originals => originals.min(total),
        }
    }
}

/// Parts of the model named by `lipsync train --fit-on-originals`.
pub const FIT_PARTS: [&str; 4] = ["codebooks", "offline", "live", "priors"];

impl Default for AugmentSettings {
    fn default() -> Self {
        Self {
            copies: 2,
            seed: 14,
            tempo: Chance::new(0.4, 0.85, 1.15),
            pitch_cents: Chance::new(0.4, -250.0, 250.0),
            vtlp: Chance::new(0.7, 0.85, 1.18),
            reverb_rt60: Chance::new(0.4, 0.15, 0.6),
            reverb_drr_db: [0.0, 12.0],
            eq_gain_db: Chance::new(0.5, -8.0, 8.0),
            low_cut_hz: Chance::new(0.3, 60.0, 250.0),
            high_cut_hz: Chance::new(0.3, 3800.0, 7000.0),
            noise_snr_db: Chance::new(0.6, 10.0, 30.0),
            babble_share: 0.5,
            level_db: Chance::new(0.7, -15.0, 6.0),
            codebooks_from: FitClips::Originals,
            offline_refiner_from: FitClips::All,
            live_from: FitClips::All,
            priors_from: FitClips::All,
        }
    }
}

/// Names accepted by [`AugmentSettings::only`], in chain order.
pub const AUGMENTATIONS: [&str; 9] = [
    "tempo", "pitch", "vtlp", "reverb", "eq", "lowcut", "highcut", "noise", "level",
];

impl AugmentSettings {
    /// These settings with every perturbation not named in `names` switched off (`all` keeps
    /// every one). Unknown names are an error that lists the known ones.
    pub fn only(mut self, names: &[&str]) -> Result<Self, String> {
        if let Some(bad) = names
            .iter()
            .find(|n| **n != "all" && !AUGMENTATIONS.contains(n))
        {
            return Err(format!(
                "unknown augmentation '{bad}' (known: all, {})",
                AUGMENTATIONS.join(", ")
            ));
        }
        if names.contains(&"all") {
            return Ok(self);
        }
        let keep = |name: &str, c: &mut Chance| {
            if !names.contains(&name) {
                c.probability = 0.0;
            }
        };
        keep("tempo", &mut self.tempo);
        keep("pitch", &mut self.pitch_cents);
        keep("vtlp", &mut self.vtlp);
        keep("reverb", &mut self.reverb_rt60);
        keep("eq", &mut self.eq_gain_db);
        keep("lowcut", &mut self.low_cut_hz);
        keep("highcut", &mut self.high_cut_hz);
        keep("noise", &mut self.noise_snr_db);
        keep("level", &mut self.level_db);
        Ok(self)
    }

    /// These settings with the parts named in `names` (of [`FIT_PARTS`], or `none`) fitted on
    /// the original clips and the others on every clip.
    pub fn fit_on_originals(mut self, names: &[&str]) -> Result<Self, String> {
        if let Some(bad) = names
            .iter()
            .find(|n| **n != "none" && !FIT_PARTS.contains(n))
        {
            return Err(format!(
                "unknown model part '{bad}' (known: none, {})",
                FIT_PARTS.join(", ")
            ));
        }
        let pick = |name: &str| {
            if names.contains(&name) {
                FitClips::Originals
            } else {
                FitClips::All
            }
        };
        self.codebooks_from = pick("codebooks");
        self.offline_refiner_from = pick("offline");
        self.live_from = pick("live");
        self.priors_from = pick("priors");
        Ok(self)
    }

    /// Checks ranges and probabilities.
    pub fn check(&self) -> Result<(), String> {
        let chances = [
            ("tempo", self.tempo, 0.5, 2.0),
            ("pitch_cents", self.pitch_cents, -1200.0, 1200.0),
            ("vtlp", self.vtlp, 0.5, 2.0),
            ("reverb_rt60", self.reverb_rt60, 0.01, 3.0),
            ("eq_gain_db", self.eq_gain_db, -24.0, 24.0),
            ("low_cut_hz", self.low_cut_hz, 1.0, 2000.0),
            ("high_cut_hz", self.high_cut_hz, 1000.0, 24_000.0),
            ("noise_snr_db", self.noise_snr_db, -20.0, 100.0),
            ("level_db", self.level_db, -60.0, 20.0),
        ];
        for (name, c, lo, hi) in chances {
            let [a, b] = c.range;
            if !((0.0..=1.0).contains(&c.probability) && lo <= a && a <= b && b <= hi) {
                return Err(format!(
                    "augment.{name}: probability {} (0..=1) and range [{a}, {b}] (within [{lo}, {hi}])",
                    c.probability
                ));
            }
        }
        let [a, b] = self.reverb_drr_db;
        if !(a <= b && a >= -30.0 && b <= 40.0 && (0.0..=1.0).contains(&self.babble_share)) {
            return Err(format!(
                "augment.reverb_drr_db [{a}, {b}] (within [-30, 40]) or babble_share {} (0..=1)",
                self.babble_share
            ));
        }
        if self.copies == 0 || self.copies > 16 {
            return Err(format!("augment.copies = {} (1..=16)", self.copies));
        }
        Ok(())
    }
}

/// What was done to one augmented copy (for tests and reports).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recipe {
    /// Tempo factor, if changed.
    pub tempo: Option<f64>,
    /// Pitch shift in cents, if any.
    pub pitch_cents: Option<f64>,
    /// Formant factor, if any.
    pub vtlp: Option<f64>,
    /// RT60 and direct-to-reverberant ratio, if reverberant.
    pub reverb: Option<(f64, f64)>,
    /// Equaliser bands (Hz, Q, dB), if coloured.
    pub eq: Vec<(f64, f64, f64)>,
    /// High-pass cut-off, if any.
    pub low_cut_hz: Option<f64>,
    /// Low-pass cut-off, if any.
    pub high_cut_hz: Option<f64>,
    /// SNR and the two babble talkers (indices into the clips), if noisy.
    pub noise: Option<(f64, Option<[usize; 2]>)>,
    /// Level change, if any.
    pub level_db: Option<f64>,
}

/// Draws the recipe of copy `copy` of clip `index` among `clip_count` clips.
pub fn draw_recipe(
    settings: &AugmentSettings,
    copy: usize,
    index: usize,
    id: &str,
    clip_count: usize,
) -> Recipe {
    let mut rng = seeded_rng(settings.seed, &format!("augment/{copy}/{id}"));
    let rng = &mut rng;
    let tempo = settings.tempo.log_uniform(rng);
    let pitch_cents = settings.pitch_cents.uniform(rng);
    let vtlp = settings.vtlp.log_uniform(rng);
    let drr = settings.reverb_drr_db[0]
        + (settings.reverb_drr_db[1] - settings.reverb_drr_db[0]) * rng.gen::<f64>();
    let reverb = settings.reverb_rt60.uniform(rng).map(|rt| (rt, drr));
    let mut eq = Vec::new();
    for _ in 0..3 {
        let hz = (150f64.ln() + (5000f64 / 150.0).ln() * rng.gen::<f64>()).exp();
        let q = 0.7 + 1.3 * rng.gen::<f64>();
        if let Some(db) = settings.eq_gain_db.uniform(rng) {
            eq.push((hz, q, db));
        }
    }
    let low_cut_hz = settings.low_cut_hz.log_uniform(rng);
    let high_cut_hz = settings.high_cut_hz.log_uniform(rng);
    let is_babble = rng.gen::<f64>() < settings.babble_share && clip_count >= 3;
    let mut other = || {
        // Another clip than this one, uniformly.
        let k = rng.gen_range(0..clip_count - 1);
        if k >= index {
            k + 1
        } else {
            k
        }
    };
    let talkers = is_babble.then(|| [other(), other()]);
    let noise = settings.noise_snr_db.uniform(rng).map(|snr| (snr, talkers));
    let level_db = settings.level_db.uniform(rng);
    Recipe {
        tempo,
        pitch_cents,
        vtlp,
        reverb,
        eq,
        low_cut_hz,
        high_cut_hz,
        noise,
        level_db,
    }
}

/// Applies `recipe` to `clips[index]` (the babble talkers come from `clips`). The noise and the
/// room draw from a generator of their own, seeded like the recipe.
pub fn apply_recipe(recipe: &Recipe, clips: &[Clip], index: usize, copy: usize, seed: u64) -> Clip {
    let clip = &clips[index];
    let rate = clip.audio.sample_rate;
    let mut rng = seeded_rng(seed, &format!("augment-signal/{copy}/{}", clip.info.id));
    let mut x = clip.audio.samples.clone();
    let mut time_factor = 1.0;
    if let Some(t) = recipe.tempo {
        x = change_tempo(&x, rate, t);
        time_factor = t;
    }
    if let Some(c) = recipe.pitch_cents {
        x = shift_pitch(&x, rate, c);
    }
    if let Some(a) = recipe.vtlp {
        x = warp_formants(&x, rate, a);
    }
    if let Some((rt60, drr)) = recipe.reverb {
        let level = crate::audio::transform::mean_power(&x);
        x = convolve(&x, &room_response(rate, rt60, drr, &mut rng));
        // The room changes the sound, not the level: that is `level_db`'s job.
        let after = crate::audio::transform::mean_power(&x);
        if after > 0.0 {
            let g = (level / after).sqrt() as f32;
            x.iter_mut().for_each(|v| *v *= g);
        }
    }
    for &(hz, q, db) in &recipe.eq {
        x = Biquad::peaking(rate, hz, q, db).apply(&x);
    }
    if recipe.low_cut_hz.is_some() || recipe.high_cut_hz.is_some() {
        x = band_limit(&x, rate, recipe.low_cut_hz, recipe.high_cut_hz);
    }
    if let Some((snr, talkers)) = recipe.noise {
        let noise = match talkers {
            Some([a, b]) => babble(
                &[&clips[a].audio.samples[..], &clips[b].audio.samples[..]],
                x.len(),
            ),
            None => gaussian_noise(x.len(), &mut rng),
        };
        x = mix_at_snr(&x, &noise, snr);
    }
    if let Some(db) = recipe.level_db {
        x = apply_gain_db(&x, db);
    }
    let mut out = retime_faces(clip, time_factor);
    out.info.id = format!("{}~aug{copy}", clip.info.id);
    out.info.seconds = x.len() as f32 / rate as f32;
    out.audio = Audio {
        samples: x,
        sample_rate: rate,
    };
    out
}

/// `clip` with its face track (shapes, `found`, nose) resampled for audio played `factor`
/// times faster: new frame `j` is the old track at frame `j * factor`, linearly interpolated;
/// a frame is found when both frames it is made from were.
pub fn retime_faces(clip: &Clip, factor: f64) -> Clip {
    if factor == 1.0 || clip.faces.is_empty() {
        return clip.clone();
    }
    let old = clip.faces.len();
    let new = ((old as f64 / factor).round() as usize).max(1);
    let at = |j: usize| -> (usize, usize, f32) {
        let t = (j as f64 * factor).min((old - 1) as f64);
        let i = t.floor() as usize;
        (i, (i + 1).min(old - 1), (t - i as f64) as f32)
    };
    let faces: Vec<FaceShape> = (0..new)
        .map(|j| {
            let (i, k, t) = at(j);
            clip.faces[i].lerp(&clip.faces[k], t)
        })
        .collect();
    let found_at = |i: usize| clip.found.get(i).copied().unwrap_or(true);
    let found = (0..new)
        .map(|j| {
            let (i, k, _) = at(j);
            found_at(i) && found_at(k)
        })
        .collect();
    let nose_tip = clip.nose_tip.as_ref().map(|nose| {
        (0..new)
            .map(|j| {
                let (i, k, t) = at(j);
                let (a, b) = (nose[i.min(nose.len() - 1)], nose[k.min(nose.len() - 1)]);
                (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
            })
            .collect()
    });
    Clip {
        info: clip.info.clone(),
        audio: clip.audio.clone(),
        faces,
        found,
        nose_tip,
    }
}

/// The originals followed by `settings.copies` augmented copies of every clip (copy-major,
/// clips in order), calling `done` once per copy made. Deterministic whatever the threads.
pub fn augmented_clips(
    clips: &[Clip],
    settings: &AugmentSettings,
    done: &(dyn Fn() + Sync),
) -> Vec<Clip> {
    let made: Vec<Clip> = (0..settings.copies * clips.len())
        .into_par_iter()
        .map(|n| {
            let (copy, index) = (n / clips.len(), n % clips.len());
            let recipe = draw_recipe(settings, copy, index, &clips[index].info.id, clips.len());
            let c = apply_recipe(&recipe, clips, index, copy, settings.seed);
            done();
            c
        })
        .collect();
    clips.iter().cloned().chain(made).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::transform::{mean_power, snr_db};
    use crate::corpus::{ClipInfo, Split};

    const RATE: u32 = 16_000;

    /// A clip whose mouth opens exactly while a 200 Hz buzz sounds: bursts of 6 face frames
    /// every 20 frames, starting at frame 5.
    fn bursty_clip(id: &str, frames: usize) -> Clip {
        let samples_per_face = RATE as usize / 25;
        let open = |j: usize| j >= 5 && (j - 5) % 20 < 6;
        let samples = (0..frames * samples_per_face)
            .map(|i| {
                let on = open(i / samples_per_face);
                let buzz = ((i as f32) * 2.0 * std::f32::consts::PI * 200.0 / RATE as f32).sin();
                if on {
                    0.4 * buzz
                } else {
                    0.0
                }
            })
            .collect();
        let faces = (0..frames)
            .map(|j| {
                let mut f = FaceShape::default();
                let slot = crate::face::slot_of(66).expect("the test's input is valid");
                f.xy[2 * slot + 1] = if open(j) { 0.1 } else { 0.0 };
                f
            })
            .collect();
        Clip {
            info: ClipInfo {
                id: id.into(),
                speaker: "s".into(),
                language: "en".into(),
                text: String::new(),
                seconds: frames as f32 / 25.0,
                split: Split::Train,
            },
            audio: Audio {
                samples,
                sample_rate: RATE,
            },
            faces,
            found: vec![true; frames],
            nose_tip: Some(vec![(0.0, -1.0); frames]),
        }
    }

    /// Per face frame: does the audio sound (energy) / is the mouth open.
    fn audio_on(clip: &Clip) -> Vec<bool> {
        clip.audio
            .samples
            .chunks(RATE as usize / 25)
            .map(|c| mean_power(c) > 0.01)
            .collect()
    }

    fn mouth_open(clip: &Clip) -> Vec<bool> {
        clip.faces.iter().map(|f| f.lip_height() > 0.05).collect()
    }

    fn only(names: &[&str]) -> AugmentSettings {
        AugmentSettings::default()
            .only(names)
            .expect("the test's input is valid")
    }

    #[test]
    fn a_tempo_change_keeps_audio_and_face_in_step() {
        let clips = vec![bursty_clip("a", 200)];
        for tempo in [0.85, 1.15] {
            let recipe = Recipe {
                tempo: Some(tempo),
                ..Recipe::default()
            };
            let out = apply_recipe(&recipe, &clips, 0, 0, 1);
            let expected = (200.0 / tempo).round() as usize;
            assert_eq!(out.faces.len(), expected);
            let audio_faces = out.audio.samples.len() as f64 / (RATE as f64 / 25.0);
            assert!((audio_faces - expected as f64).abs() <= 1.0);
            let (sound, open) = (audio_on(&out), mouth_open(&out));
            let n = sound.len().min(open.len());
            let disagree = (0..n).filter(|&j| sound[j] != open[j]).count();
            // Only boundary frames, where a burst edge falls inside a frame, may disagree.
            let edges = (1..n).filter(|&j| open[j] != open[j - 1]).count();
            assert!(
                disagree <= edges,
                "{tempo}: {disagree} frames out of step ({edges} edges)"
            );
            // And the bursts really moved: the original's 10th burst starts at frame 185.
            let first_open_after = |t: f64| {
                (0..n)
                    .find(|&j| open[j] && j as f64 >= t)
                    .expect("the test's input is valid")
            };
            let shifted = first_open_after(180.0 / tempo - 2.0);
            assert!(
                (shifted as f64 - 185.0 / tempo).abs() <= 1.0,
                "{tempo}: {shifted}"
            );
        }
    }

    #[test]
    fn pitch_and_formant_changes_keep_the_timing() {
        let clips = vec![bursty_clip("a", 100)];
        let recipe = Recipe {
            pitch_cents: Some(200.0),
            vtlp: Some(0.9),
            ..Recipe::default()
        };
        let out = apply_recipe(&recipe, &clips, 0, 0, 1);
        assert_eq!(out.faces, clips[0].faces);
        assert_eq!(out.audio.samples.len(), clips[0].audio.samples.len());
        assert_eq!(audio_on(&out), audio_on(&clips[0]));
    }

    #[test]
    fn the_seed_reproduces_the_data() {
        let clips: Vec<Clip> = (0..4).map(|i| bursty_clip(&format!("c{i}"), 60)).collect();
        let settings = AugmentSettings::default();
        let a = augmented_clips(&clips, &settings, &|| {});
        let b = augmented_clips(&clips, &settings, &|| {});
        assert_eq!(a.len(), clips.len() * (1 + settings.copies));
        assert_eq!(a, b);
        assert_eq!(&a[..4], &clips[..]);
        assert_eq!(a[4].info.id, "c0~aug0");
        let other = AugmentSettings {
            seed: settings.seed + 1,
            ..settings
        };
        let c = augmented_clips(&clips, &other, &|| {});
        assert_ne!(a[4..], c[4..]);
    }

    #[test]
    fn additive_noise_hits_its_drawn_snr() {
        let clips: Vec<Clip> = (0..3).map(|i| bursty_clip(&format!("c{i}"), 60)).collect();
        for babble_share in [0.0, 1.0] {
            let settings = AugmentSettings {
                babble_share,
                noise_snr_db: Chance::new(1.0, 10.0, 30.0),
                ..only(&["noise"])
            };
            let recipe = draw_recipe(&settings, 0, 1, "c1", clips.len());
            let (snr, talkers) = recipe.noise.expect("the test's input is valid");
            assert!((10.0..=30.0).contains(&snr));
            assert_eq!(talkers.is_some(), babble_share == 1.0);
            if let Some(t) = talkers {
                assert!(!t.contains(&1), "a clip is not its own babble");
            }
            let out = apply_recipe(&recipe, &clips, 1, 0, settings.seed);
            let added: Vec<f32> = out
                .audio
                .samples
                .iter()
                .zip(&clips[1].audio.samples)
                .map(|(a, b)| a - b)
                .collect();
            assert!((snr_db(&clips[1].audio.samples, &added) - snr).abs() < 0.01);
        }
    }

    #[test]
    fn only_switches_off_the_others_and_rejects_unknown_names() {
        let s = only(&["vtlp", "level"]);
        assert!(s.vtlp.probability > 0.0 && s.level_db.probability > 0.0);
        assert_eq!(s.tempo.probability, 0.0);
        assert_eq!(s.noise_snr_db.probability, 0.0);
        let r = draw_recipe(&s, 0, 0, "x", 5);
        assert!(r.tempo.is_none() && r.noise.is_none() && r.reverb.is_none() && r.eq.is_empty());
        assert!(AugmentSettings::default().only(&["vltp"]).is_err());
        assert_eq!(
            AugmentSettings::default()
                .only(&["all"])
                .expect("the test's input is valid"),
            AugmentSettings::default()
        );
    }

    #[test]
    fn drawn_values_stay_in_their_ranges() {
        let s = AugmentSettings::default();
        for i in 0..200 {
            let r = draw_recipe(&s, i % 2, i, &format!("k{i}"), 300);
            if let Some(v) = r.vtlp {
                assert!((0.85..=1.18).contains(&v));
            }
            if let Some(t) = r.tempo {
                assert!((0.85..=1.15).contains(&t));
            }
            if let Some((rt, drr)) = r.reverb {
                assert!((0.15..=0.6).contains(&rt) && (0.0..=12.0).contains(&drr));
            }
        }
        assert!(s.check().is_ok());
        let bad = AugmentSettings {
            vtlp: Chance::new(1.5, 0.85, 1.18),
            ..s
        };
        assert!(bad.check().is_err());
    }
}
