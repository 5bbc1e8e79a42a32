//! Transformed test sets: the held-out clips through rooms, microphones, noise and voices that
//! training never uses, so that `lipsync eval --conditions` can show what each costs.

use crate::audio::transform::{
    apply_gain_db, babble, convolve, gaussian_noise, mean_power, mix_at_snr, room_response,
    seeded_rng, shift_pitch, telephone_band, warp_formants,
};
use crate::corpus::Clip;
use rand::Rng;
use rayon::prelude::*;
use std::fmt;

/// One way of transforming every test clip. Timing is never changed, so the face tracks stay
/// the truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Condition {
    /// The clips as recorded.
    Clean,
    /// Formants moved by this factor, pitch kept (vocal-tract length).
    FormantWarp(f64),
    /// Pitch and formants moved by this many cents (sox `pitch`).
    Pitch(f64),
    /// Band-limited to 300-3400 Hz.
    Telephone,
    /// A synthetic room: RT60 (s) and direct-to-reverberant ratio (dB).
    Room {
        /// Decay time to -60 dB, seconds.
        rt60: f64,
        /// Direct-to-reverberant energy ratio, dB.
        drr_db: f64,
    },
    /// White Gaussian noise at this SNR (dB, over the whole clip).
    WhiteNoise(f64),
    /// Two other test clips talking at once at this SNR (dB).
    Babble(f64),
    /// The level changed by this many dB.
    Gain(f64),
}

/// The standard set of `lipsync eval --conditions standard`: every one outside the ranges
/// augmented training draws from (formants 0.85-1.18, pitch +-250 cents, RT60 0.15-0.6 s,
/// SNR 10-30 dB, band limits 60-250 Hz / 3.8-7 kHz, level -15..+6 dB), except the two noise
/// conditions at the edges of the noise range (20 and 10 dB), which the targets name.
pub const STANDARD: [Condition; 12] = [
    Condition::Clean,
    Condition::FormantWarp(0.8),
    Condition::FormantWarp(1.25),
    Condition::Pitch(-400.0),
    Condition::Pitch(300.0),
    Condition::Telephone,
    Condition::Room {
        rt60: 0.9,
        drr_db: -3.0,
    },
    Condition::WhiteNoise(20.0),
    Condition::WhiteNoise(10.0),
    Condition::WhiteNoise(5.0),
    Condition::Babble(10.0),
    Condition::Gain(-20.0),
];

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Condition::Clean => write!(f, "clean"),
            Condition::FormantWarp(a) => write!(f, "warp:{a}"),
            Condition::Pitch(c) => write!(f, "pitch:{c}"),
            Condition::Telephone => write!(f, "telephone"),
            Condition::Room { rt60, drr_db } => write!(f, "room:{rt60}:{drr_db}"),
            Condition::WhiteNoise(snr) => write!(f, "white:{snr}"),
            Condition::Babble(snr) => write!(f, "babble:{snr}"),
            Condition::Gain(db) => write!(f, "gain:{db}"),
        }
    }
}

impl Condition {
    /// Reads the spelling of `Display` (`clean`, `warp:0.8`, `pitch:-400`, `telephone`,
    /// `room:0.9:-3`, `white:20`, `babble:10`, `gain:-20`).
    pub fn parse(text: &str) -> Result<Condition, String> {
        let mut parts = text.trim().split(':');
        let name = parts.next().unwrap_or_default();
        let numbers: Vec<f64> = parts
            .map(|p| {
                p.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("condition '{text}': '{p}' is not a number"))
            })
            .collect::<Result<_, _>>()?;
        let wrong = |wanted: &str| {
            Err(format!(
                "condition '{text}': expected {wanted} (known: clean, warp:F, pitch:CENTS, \
                 telephone, room:RT60:DRR, white:SNR, babble:SNR, gain:DB)"
            ))
        };
        let one = |v: &[f64]| (v.len() == 1).then(|| v[0]);
        match name {
            "clean" if numbers.is_empty() => Ok(Condition::Clean),
            "telephone" if numbers.is_empty() => Ok(Condition::Telephone),
            "warp" => match one(&numbers) {
                Some(a) if (0.5..=2.0).contains(&a) => Ok(Condition::FormantWarp(a)),
                _ => wrong("warp:F with F in 0.5..2"),
            },
            "pitch" => match one(&numbers) {
                Some(c) if c.abs() <= 1200.0 => Ok(Condition::Pitch(c)),
                _ => wrong("pitch:CENTS with |CENTS| <= 1200"),
            },
            "room" => match numbers[..] {
                [rt60, drr_db] if (0.01..=3.0).contains(&rt60) => {
                    Ok(Condition::Room { rt60, drr_db })
                }
                _ => wrong("room:RT60:DRR with RT60 in 0.01..3 s"),
            },
            "white" => {
                one(&numbers).map_or_else(|| wrong("white:SNR"), |s| Ok(Condition::WhiteNoise(s)))
            }
            "babble" => {
                one(&numbers).map_or_else(|| wrong("babble:SNR"), |s| Ok(Condition::Babble(s)))
            }
            "gain" => one(&numbers).map_or_else(|| wrong("gain:DB"), |d| Ok(Condition::Gain(d))),
            _ => wrong("one of the known conditions"),
        }
    }

    /// Every clip of `clips` transformed, in order. Random parts (noise, room, babble talkers)
    /// come from a generator seeded by `seed`, the condition and the clip id, so the same clips
    /// give the same set on every run and thread count.
    pub fn apply(&self, clips: &[Clip], seed: u64) -> Vec<Clip> {
        (0..clips.len())
            .into_par_iter()
            .map(|i| {
                let clip = &clips[i];
                let mut rng = seeded_rng(seed, &format!("condition/{self}/{}", clip.info.id));
                let mut out = clip.clone();
                out.audio.samples = self.transform(clips, i, &mut rng);
                out
            })
            .collect()
    }

    fn transform(&self, clips: &[Clip], i: usize, rng: &mut rand_pcg::Pcg64) -> Vec<f32> {
        let x = &clips[i].audio.samples;
        let rate = clips[i].audio.sample_rate;
        match *self {
            Condition::Clean => x.clone(),
            Condition::FormantWarp(a) => warp_formants(x, rate, a),
            Condition::Pitch(c) => shift_pitch(x, rate, c),
            Condition::Telephone => telephone_band(x, rate),
            Condition::Room { rt60, drr_db } => {
                let wet = convolve(x, &room_response(rate, rt60, drr_db, rng));
                let g = (mean_power(x) / mean_power(&wet).max(1e-30)).sqrt() as f32;
                wet.into_iter().map(|v| v * g).collect()
            }
            Condition::WhiteNoise(snr) => mix_at_snr(x, &gaussian_noise(x.len(), rng), snr),
            Condition::Babble(snr) => {
                let others: Vec<usize> = (0..clips.len()).filter(|&k| k != i).collect();
                if others.is_empty() {
                    return x.clone();
                }
                // Two different talkers when there are two.
                let ia = rng.gen_range(0..others.len());
                let ib = (ia + 1 + rng.gen_range(0..others.len().max(2) - 1)) % others.len();
                let (a, b) = (others[ia], others[ib]);
                let talkers = [&clips[a].audio.samples[..], &clips[b].audio.samples[..]];
                mix_at_snr(x, &babble(&talkers, x.len()), snr)
            }
            Condition::Gain(db) => apply_gain_db(x, db),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::transform::snr_db;
    use crate::audio::Audio;
    use crate::corpus::{ClipInfo, Split};

    fn clip(id: &str, phase: f32) -> Clip {
        let samples = (0..16_000)
            .map(|i| 0.3 * ((i as f32) * 0.07 + phase).sin() * (i as f32 * 0.001).sin())
            .collect();
        Clip {
            info: ClipInfo {
                id: id.into(),
                speaker: "s".into(),
                language: "en".into(),
                text: String::new(),
                seconds: 1.0,
                split: Split::Test,
            },
            audio: Audio {
                samples,
                sample_rate: 16_000,
            },
            faces: vec![Default::default(); 25],
            found: vec![true; 25],
            nose_tip: None,
        }
    }

    #[test]
    fn every_standard_condition_reads_back_from_its_name() {
        for c in STANDARD {
            assert_eq!(Condition::parse(&c.to_string()), Ok(c));
        }
        assert!(Condition::parse("white").is_err());
        assert!(Condition::parse("warp:abc").is_err());
        assert!(Condition::parse("room:0.5").is_err());
        assert!(Condition::parse("loud:3").is_err());
    }

    #[test]
    fn noise_conditions_hit_their_snr_and_keep_the_faces() {
        let clips: Vec<Clip> = (0..3).map(|i| clip(&format!("c{i}"), i as f32)).collect();
        for c in [
            Condition::WhiteNoise(10.0),
            Condition::Babble(10.0),
            Condition::WhiteNoise(5.0),
        ] {
            let out = c.apply(&clips, 1);
            for (o, i) in out.iter().zip(&clips) {
                let added: Vec<f32> = o
                    .audio
                    .samples
                    .iter()
                    .zip(&i.audio.samples)
                    .map(|(a, b)| a - b)
                    .collect();
                let target = match c {
                    Condition::WhiteNoise(s) | Condition::Babble(s) => s,
                    _ => unreachable!(),
                };
                assert!(
                    (snr_db(&i.audio.samples, &added) - target).abs() < 0.01,
                    "{c}"
                );
                assert_eq!(o.faces, i.faces);
                assert_eq!(o.info, i.info);
            }
        }
    }

    #[test]
    fn the_seed_reproduces_every_condition() {
        // Five clips, so that the babble talkers (two of the other four) depend on the seed.
        let clips: Vec<Clip> = (0..5).map(|i| clip(&format!("c{i}"), i as f32)).collect();
        for c in STANDARD {
            let a = c.apply(&clips, 7);
            assert_eq!(a, c.apply(&clips, 7), "{c}");
            assert_eq!(
                a[0].audio.samples.len(),
                clips[0].audio.samples.len(),
                "{c}"
            );
            let random = matches!(
                c,
                Condition::WhiteNoise(_) | Condition::Babble(_) | Condition::Room { .. }
            );
            if random {
                assert_ne!(a, c.apply(&clips, 8), "{c}");
            }
        }
        assert_eq!(Condition::Clean.apply(&clips, 1), clips);
    }
}
