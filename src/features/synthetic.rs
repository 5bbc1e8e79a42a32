//! Reproducible speech-like test signals for tests, benchmarks and the native-equals-wasm check.
//!
//! The signal is defined in continuous time (vowels as formant-shaped harmonics of a gliding f0,
//! fricatives and room noise as sums of fixed sinusoids, raised-cosine fades between segments),
//! so sampling it at two rates gives the same sound, band-limited to 7.5 kHz (or 0.48 x the
//! rate when that is lower). Everything is computed with `libm`, so native and wasm builds
//! produce the same samples.

use core::f64::consts::PI;

/// Segment kinds, with their level in dB of mean-square power.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Vowel {
        f0_start: f64,
        f0_end: f64,
        formants: [f64; 3],
    },
    Fricative,
    Pause,
}

#[derive(Clone, Copy, Debug)]
struct Segment {
    start: f64,
    duration: f64,
    kind: Kind,
    level_db: f64,
}

/// Knuth's MMIX linear congruential generator: tiny, portable, reproducible.
struct Lcg(u64);

impl Lcg {
    fn next_unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_unit()
    }
}

/// Band limit of the test signals.
const BAND_LIMIT_HZ: f64 = 7_500.0;
/// Fade at every segment boundary.
const FADE_S: f64 = 0.015;
/// Sinusoids in the room noise and in fricatives.
const NOISE_PARTIALS: usize = 48;

fn plan(seconds: f64, seed: u64) -> Vec<Segment> {
    let mut rng = Lcg(seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut segments = Vec::new();
    let mut t = 0.0;
    let mut push = |t: &mut f64, duration: f64, kind: Kind, level_db: f64| {
        segments.push(Segment {
            start: *t,
            duration,
            kind,
            level_db,
        });
        *t += duration;
    };
    push(&mut t, 0.3, Kind::Pause, -65.0);
    while t < seconds {
        let syllables = 2 + (rng.next_unit() * 4.0) as usize;
        for _ in 0..syllables {
            if rng.next_unit() < 0.4 {
                let d = rng.uniform(0.06, 0.12);
                let level = rng.uniform(-38.0, -30.0);
                push(&mut t, d, Kind::Fricative, level);
            }
            let f0_start = rng.uniform(95.0, 220.0);
            let kind = Kind::Vowel {
                f0_start,
                f0_end: f0_start * rng.uniform(0.8, 1.25),
                formants: [
                    rng.uniform(300.0, 850.0),
                    rng.uniform(900.0, 2400.0),
                    rng.uniform(2400.0, 3200.0),
                ],
            };
            let d = rng.uniform(0.12, 0.26);
            let level = rng.uniform(-26.0, -14.0);
            push(&mut t, d, kind, level);
        }
        let d = rng.uniform(0.15, 0.4);
        push(&mut t, d, Kind::Pause, -65.0);
    }
    segments
}

fn formant_gain(f: f64, formants: &[f64; 3]) -> f64 {
    let bandwidths = [90.0, 120.0, 180.0];
    let mut g = 0.0;
    for (i, (&centre, &bw)) in formants.iter().zip(&bandwidths).enumerate() {
        let x = (f - centre) / bw;
        g += (1.0 / (1.0 + x * x)) / (1 + i) as f64;
    }
    // Spectral tilt of the glottal source.
    g / (1.0 + f / 500.0)
}

/// Fixed partials of the noise: frequency and phase.
fn noise_partials(seed: u64, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let mut rng = Lcg(seed.wrapping_add(0x2545_F491_4F6C_DD1D));
    (0..NOISE_PARTIALS)
        .map(|_| (rng.uniform(lo, hi), rng.uniform(0.0, 2.0 * PI)))
        .collect()
}

/// `seconds` of a speech-like signal at `sample_rate`: syllables of vowels (-26..-14 dB) and
/// fricatives (-38..-30 dB) separated by pauses of room noise (-65 dB), starting with a
/// 0.3 s pause. The same `seed` gives the same sound at every sample rate.
pub fn speech_like(sample_rate: u32, seconds: f32, seed: u64) -> Vec<f32> {
    let rate = f64::from(sample_rate);
    let seconds = f64::from(seconds.max(0.0));
    let band = BAND_LIMIT_HZ.min(0.48 * rate);
    let segments = plan(seconds, seed);
    let room = noise_partials(seed, 60.0, band);
    let hiss = noise_partials(seed ^ 1, 2_500.0_f64.min(band * 0.5), band);
    // RMS of each vowel's harmonic series at its mid f0, so levels come out as planned.
    let norms: Vec<f64> = segments
        .iter()
        .map(|seg| match seg.kind {
            Kind::Vowel {
                f0_start,
                f0_end,
                formants,
            } => {
                let mid_f0 = 0.5 * (f0_start + f0_end);
                let mut power = 0.0;
                let mut h = 1.0;
                while h * mid_f0 < band {
                    let g = formant_gain(h * mid_f0, &formants);
                    power += 0.5 * g * g;
                    h += 1.0;
                }
                libm::sqrt(power.max(1e-30))
            }
            _ => 1.0,
        })
        .collect();
    let count = libm::floor(seconds * rate) as usize;
    let mut out = Vec::with_capacity(count);
    let mut current = 0;
    for n in 0..count {
        let t = n as f64 / rate;
        while current + 1 < segments.len()
            && t >= segments[current].start + segments[current].duration
        {
            current += 1;
        }
        let seg = &segments[current];
        let local = t - seg.start;
        let fade_in = (local / FADE_S).min(1.0);
        let fade_out = ((seg.duration - local) / FADE_S).clamp(0.0, 1.0);
        let fade = 0.25 * (1.0 - libm::cos(PI * fade_in)) * (1.0 - libm::cos(PI * fade_out));
        let rms = libm::pow(10.0, seg.level_db / 20.0);
        let value = match seg.kind {
            Kind::Vowel {
                f0_start,
                f0_end,
                formants,
            } => {
                let slope = (f0_end - f0_start) / seg.duration;
                let f0 = f0_start + slope * local;
                let phase = 2.0 * PI * (f0_start * local + 0.5 * slope * local * local);
                let mut sum = 0.0;
                let mut h = 1.0;
                while h * f0 < band {
                    sum += formant_gain(h * f0, &formants) * libm::sin(h * phase);
                    h += 1.0;
                }
                sum / norms[current]
            }
            Kind::Fricative => partial_sum(&hiss, t),
            Kind::Pause => partial_sum(&room, t),
        };
        out.push((rms * fade * value) as f32);
    }
    out
}

/// Sum of unit sinusoids scaled to unit mean square.
fn partial_sum(partials: &[(f64, f64)], t: f64) -> f64 {
    let mut sum = 0.0;
    for &(f, phase) in partials {
        sum += libm::sin(2.0 * PI * f * t + phase);
    }
    sum * libm::sqrt(2.0 / partials.len() as f64)
}

/// Times (start, end) in seconds of the pauses of [`speech_like`] with the same arguments.
pub fn speech_like_pauses(seconds: f32, seed: u64) -> Vec<(f64, f64)> {
    plan(f64::from(seconds), seed)
        .iter()
        .filter(|s| matches!(s.kind, Kind::Pause))
        .map(|s| (s.start, s.start + s.duration))
        .collect()
}

/// Feature values of fixed synthetic inputs, covering the batch analysis (raw frames, features,
/// threshold, means) and the streaming front end with adaptive normalisation, at 22.05 kHz
/// (fractional frame centres) and 48 kHz. Native and wasm builds must give the same bits; the
/// test suites compare this against a committed fixture.
pub fn fingerprint() -> Vec<f32> {
    use super::{analyse, FrontEndConfig, Normalisation, StreamFrame, StreamingFrontEnd};

    let cfg = FrontEndConfig::default();
    let mut out = Vec::new();
    for (rate, seed) in [(22_050u32, 2024u64), (48_000, 2025)] {
        let samples = speech_like(rate, 1.0, seed);
        let Ok(analysis) = analyse(&samples, rate, &cfg) else {
            out.push(f32::NAN);
            continue;
        };
        out.push(analysis.threshold);
        out.extend_from_slice(&analysis.means);
        out.extend(analysis.raw.iter().flatten());
        out.extend(analysis.features.iter().flatten());
        let norm = Normalisation::Adaptive {
            time_constant_s: 0.5,
        };
        let Ok(mut front) = StreamingFrontEnd::new(rate, &cfg, norm) else {
            out.push(f32::NAN);
            continue;
        };
        let mut sink = |f: &StreamFrame| out.extend_from_slice(&f.features);
        for block in samples.chunks(128) {
            front.push(block, &mut sink);
        }
        front.finish(&mut sink);
    }
    out
}

/// Feature values of fixed synthetic inputs with variance normalisation
/// ([`FrontEndConfig::normalise_variance`](super::FrontEndConfig::normalise_variance)): the batch
/// analysis (spread, scales, features) and the streaming front end with stream priors, adaptive
/// and calibrating, on speech followed by the same speech 40 dB quieter (so the level-change
/// rule runs too), at 22.05 kHz and 48 kHz. Per frame it keeps the normalised energy, c1 and the
/// sum of all 27 features (a change anywhere changes the sum), and after each stream its
/// threshold. Native and wasm builds must give the same bits.
pub fn fingerprint_variance() -> Vec<f32> {
    use super::{
        analyse, FeatureFrame, FrontEndConfig, Normalisation, StreamFrame, StreamPriors,
        StreamingFrontEnd,
    };

    fn digest(out: &mut Vec<f32>, f: &FeatureFrame) {
        out.extend_from_slice(&[f[0], f[3], f.iter().sum()]);
    }
    let cfg = FrontEndConfig {
        normalise_variance: true,
        ..FrontEndConfig::default()
    };
    let mut out = Vec::new();
    for (rate, seed) in [(22_050u32, 2024u64), (48_000, 2025)] {
        let loud = speech_like(rate, 1.5, seed);
        let mut samples = loud.clone();
        samples.extend(loud.iter().map(|x| x * 0.01));
        let (Ok(analysis), Ok(other)) = (
            analyse(&samples, rate, &cfg),
            analyse(&speech_like(rate, 2.0, seed + 1), rate, &cfg),
        ) else {
            out.push(f32::NAN);
            continue;
        };
        out.extend_from_slice(&analysis.spread);
        out.extend_from_slice(&analysis.scales);
        for f in &analysis.features {
            digest(&mut out, f);
        }
        let priors = StreamPriors::from_clips([(other.means, other.threshold, other.spread)]);
        for norm in [
            Normalisation::Adaptive {
                time_constant_s: 0.5,
            },
            Normalisation::Calibrate { seconds: 0.5 },
        ] {
            let Ok(mut front) = StreamingFrontEnd::with_priors(rate, &cfg, norm, priors.clone())
            else {
                out.push(f32::NAN);
                continue;
            };
            let mut frames = Vec::new();
            let mut sink = |f: &StreamFrame| frames.push(f.features);
            for block in samples.chunks(128) {
                front.push(block, &mut sink);
            }
            out.push(front.threshold());
            front.finish(&mut sink);
            for f in &frames {
                digest(&mut out, f);
            }
        }
    }
    out
}

/// Codewords for a live warp estimate taken from an analysis instead of a model: c1..c5 and
/// c6..c12 of 16 of its voiced frames, every `step`-th (for tests and fingerprints).
pub fn warp_reference_from(analysis: &super::Analysis, step: usize) -> super::WarpReference {
    let voiced: Vec<_> = analysis
        .features
        .iter()
        .zip(&analysis.voiced)
        .filter(|(_, &v)| v)
        .map(|(f, _)| f)
        .step_by(step.max(1))
        .take(16)
        .collect();
    super::WarpReference {
        low: voiced.iter().flat_map(|f| f[3..8].to_vec()).collect(),
        high: voiced.iter().flat_map(|f| f[8..15].to_vec()).collect(),
    }
}

/// Feature values of fixed synthetic inputs under vocal-tract-length normalisation: the batch
/// analysis under warps 0.85, 1 and 1.2 from one FFT per frame, and the streaming front end with
/// the live warp estimate (codewords taken from another signal's frames, adaptive means), at
/// 22.05 kHz and 48 kHz. Per frame it keeps c1 and the sum of all 27 features; after each stream
/// the warp it ended on and how often it switched. Native and wasm builds must give the same
/// bits.
pub fn fingerprint_vtln() -> Vec<f32> {
    use super::{
        analyse_warped, analyse_warps, FrontEndConfig, LiveWarpSettings, Normalisation,
        StreamFrame, StreamingFrontEnd,
    };

    let cfg = FrontEndConfig::default();
    let mut out = Vec::new();
    for (rate, seed) in [(22_050u32, 2024u64), (48_000, 2025)] {
        let samples = speech_like(rate, 4.0, seed);
        let (Ok(warped), Ok(other)) = (
            analyse_warps(&samples, rate, &cfg, &[0.85, 1.0, 1.2]),
            analyse_warped(&speech_like(rate, 2.0, seed + 1), rate, &cfg, 1.1),
        ) else {
            out.push(f32::NAN);
            continue;
        };
        for analysis in &warped {
            out.extend(
                analysis
                    .features
                    .iter()
                    .flat_map(|f| [f[3], f.iter().sum()]),
            );
        }
        let reference = warp_reference_from(&other, 3);
        let norm = Normalisation::Adaptive {
            time_constant_s: 0.5,
        };
        let settings = LiveWarpSettings {
            min_frames: 5,
            ..LiveWarpSettings::recommended()
        };
        let Ok(mut front) = StreamingFrontEnd::new(rate, &cfg, norm) else {
            out.push(f32::NAN);
            continue;
        };
        if front.set_live_warp(settings, reference).is_err() {
            out.push(f32::NAN);
            continue;
        }
        let mut sink =
            |f: &StreamFrame| out.extend_from_slice(&[f.features[3], f.features.iter().sum()]);
        for block in samples.chunks(128) {
            front.push(block, &mut sink);
        }
        front.finish(&mut sink);
        out.push(front.warp());
        out.push(front.live_warp_switches().unwrap_or(0) as f32);
    }
    out
}
