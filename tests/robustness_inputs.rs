//! Bad inputs, through the library and the `lipsync` command line: each gives a clear error or a
//! sane output, and nothing panics, hangs or runs out of memory. `docs/robustness.md` has the
//! table of outcomes.
#![cfg(not(target_arch = "wasm32"))]

mod robustness_support;

use std::path::Path;
use std::time::{Duration, Instant};

use lipsync_hmm::audio::{decode_bytes, decode_file, AudioError};
use lipsync_hmm::decoding::RealtimeOptions;
use lipsync_hmm::decoding::{
    realtime, run_realtime, synthesize, DecodeSettings, FaceFrame, Source, SynthError,
};
use lipsync_hmm::features::FeatureError;
use lipsync_hmm::model::{from_bytes, Model, ModelError, FORMAT_VERSION};
use lipsync_hmm::smoothing::SmoothingSettings;
use robustness_support::*;

/// A directory holding the small model, for command-line runs.
fn model_dir() -> TempDir {
    let dir = TempDir::new("cli");
    std::fs::write(dir.join("model.lsm"), tiny_model_bytes()).expect("write model");
    dir
}

fn synth_cli(dir: &TempDir, input: &Path, extra: &[&str]) -> CliRun {
    let model = dir.join("model.lsm");
    let out = dir.join("out.csv");
    let mut args = vec![
        "synth",
        input.to_str().expect("utf-8 path"),
        "--model",
        model.to_str().expect("utf-8 path"),
        "--out",
        out.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    lipsync(&args, Duration::from_secs(60))
}

/// Rows of the CSV the last successful `synth_cli` wrote.
fn output_rows(dir: &TempDir) -> usize {
    std::fs::read_to_string(dir.join("out.csv"))
        .expect("read output")
        .lines()
        .count()
        - 1
}

fn offline(samples: &[f32], rate: u32) -> Result<Vec<FaceFrame>, SynthError> {
    synthesize(
        &tiny_model(),
        samples,
        rate,
        &DecodeSettings::default(),
        &SmoothingSettings::default(),
    )
    .map(|t| t.frames)
}

fn live(samples: &[f32], rate: u32) -> Vec<FaceFrame> {
    run_realtime(
        &tiny_model(),
        samples,
        rate,
        realtime::adaptive(),
        RealtimeOptions::default(),
    )
    .expect("real-time synthesis")
}

/// The lip heights the model can show: those of its states, sequence shapes and closed mouth.
/// Without refiners (as `offline` and `live` decode) every output face is a convex mix of these
/// shapes (soft output weighs candidates, smoothing weighs neighbours), and lip height is linear
/// in the shape, so no face opens or closes beyond them.
fn lip_height_range(model: &Model) -> (f32, f32) {
    let shapes = model
        .states
        .iter()
        .chain(model.sequences.iter().flatten())
        .chain(std::iter::once(&model.silence_shape));
    shapes.fold((f32::MAX, f32::MIN), |(lo, hi), s| {
        (lo.min(s.lip_height()), hi.max(s.lip_height()))
    })
}

fn assert_sane(frames: &[FaceFrame], expected: usize) {
    assert_eq!(frames.len(), expected, "one face per 40 ms");
    let (lo, hi) = lip_height_range(&tiny_model());
    let slack = 1e-5 * (hi - lo).max(1e-3);
    for (j, f) in frames.iter().enumerate() {
        assert_eq!(f.index, j as u64);
        assert!(f.shape.is_finite() && f.log_prob.is_finite(), "frame {j}");
        let h = f.shape.lip_height();
        assert!(
            (lo - slack..=hi + slack).contains(&h),
            "frame {j}: lip height {h} outside the model's range {lo}..{hi}"
        );
    }
}

fn voiced(frames: &[FaceFrame]) -> Vec<bool> {
    frames.iter().map(|f| f.source != Source::Silence).collect()
}

fn write(dir: &TempDir, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write input");
    path
}

#[test]
fn empty_file_is_refused_clearly() {
    assert!(matches!(
        decode_bytes(&[], Some("wav")),
        Err(AudioError::Empty)
    ));
    let dir = model_dir();
    let run = synth_cli(&dir, &write(&dir, "empty.wav", &[]), &[]);
    assert!(!run.ok);
    assert!(run.stderr.contains("the file is empty"), "{}", run.stderr);
}

#[test]
fn a_tenth_of_a_second_gives_three_faces_and_one_sample_is_too_short() {
    let audio = speech(16_000, 0.1, 1);
    assert_sane(&offline(&audio.samples, 16_000).expect("0.1 s"), 3);
    assert_sane(&live(&audio.samples, 16_000), 3);
    let err = offline(&[0.1], 16_000).expect_err("one sample");
    assert!(matches!(err, SynthError::TooShort { samples: 1, .. }));
    assert!(err.to_string().contains("too short"), "{err}");

    let dir = model_dir();
    let path = write(&dir, "short.wav", &wav_i16(&audio.samples, 16_000, 1));
    let run = synth_cli(&dir, &path, &[]);
    assert!(run.ok, "{}", run.stderr);
    assert_eq!(output_rows(&dir), 3);
    let one = write(&dir, "one.wav", &wav_i16(&[0.1], 16_000, 1));
    let run = synth_cli(&dir, &one, &[]);
    assert!(
        !run.ok && run.stderr.contains("too short"),
        "{}",
        run.stderr
    );
}

#[test]
fn all_silence_keeps_the_mouth_closed() {
    let model = tiny_model();
    let zeros = vec![0.0f32; 16_000 * 10];
    for frames in [
        offline(&zeros, 16_000).expect("silence"),
        live(&zeros, 16_000),
    ] {
        assert_sane(&frames, 250);
        assert!(frames.iter().all(|f| f.source == Source::Silence));
        assert!(frames.iter().all(|f| f.shape == model.silence_shape));
    }
}

#[test]
fn white_noise_gives_a_sane_track() {
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let noise: Vec<f32> = (0..16_000 * 10)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.6
        })
        .collect();
    assert_sane(&offline(&noise, 16_000).expect("noise"), 250);
    assert_sane(&live(&noise, 16_000), 250);
}

#[test]
fn clipped_speech_gives_a_sane_track() {
    let audio = speech(16_000, 10.0, 2);
    let clipped: Vec<f32> = audio
        .samples
        .iter()
        .map(|x| (x * 30.0).clamp(-1.0, 1.0))
        .collect();
    assert!(clipped.iter().filter(|x| x.abs() >= 1.0).count() > 10_000);
    let frames = offline(&clipped, 16_000).expect("clipped");
    assert_sane(&frames, 250);
    assert!(
        voiced(&frames).iter().any(|&v| v),
        "clipped speech is still speech"
    );
    assert_sane(&live(&clipped, 16_000), 250);
}

#[test]
fn a_dc_offset_changes_little() {
    let audio = speech(16_000, 10.0, 3);
    let shifted: Vec<f32> = audio.samples.iter().map(|x| x + 0.3).collect();
    let clean = voiced(&offline(&audio.samples, 16_000).expect("clean"));
    let frames = offline(&shifted, 16_000).expect("dc");
    assert_sane(&frames, 250);
    let agree = clean
        .iter()
        .zip(voiced(&frames))
        .filter(|(a, b)| **a == *b)
        .count();
    assert!(agree >= 240, "voicing agrees on {agree} of 250 faces");
    assert_sane(&live(&shifted, 16_000), 250);
}

#[test]
fn nan_and_infinite_samples_are_named_or_replaced() {
    let mut audio = speech(16_000, 2.0, 4).samples;
    audio[1_000] = f32::NAN;
    audio[2_000] = f32::INFINITY;
    match offline(&audio, 16_000) {
        Err(SynthError::Features(FeatureError::NonFiniteSample { index: 1_000, .. })) => {}
        other => panic!("expected sample 1000 to be named, got {other:?}"),
    }
    // The live path cannot stop mid-stream: such samples count as 0.
    assert_sane(&live(&audio, 16_000), 50);

    let wav = wav_f32(&audio, 16_000, 1);
    match decode_bytes(&wav, Some("wav")) {
        Err(AudioError::NonFinite {
            frame: 1_000,
            channel: 0,
        }) => {}
        other => panic!("expected frame 1000 to be named, got {other:?}"),
    }
    let dir = model_dir();
    let run = synth_cli(&dir, &write(&dir, "nan.wav", &wav), &[]);
    assert!(!run.ok);
    assert!(
        run.stderr
            .contains("sample frame 1000, channel 0 is not a finite number"),
        "{}",
        run.stderr
    );
}

#[test]
fn eight_and_192_khz_work_and_rates_outside_are_refused() {
    for rate in [8_000, 192_000] {
        let audio = speech(rate, 4.0, 5);
        assert_sane(&offline(&audio.samples, rate).expect("rate"), 100);
        assert_sane(&live(&audio.samples, rate), 100);
    }
    let dir = model_dir();
    let run = synth_cli(
        &dir,
        &write(
            &dir,
            "8k.wav",
            &wav_i16(&speech(8_000, 2.0, 5).samples, 8_000, 1),
        ),
        &["--realtime"],
    );
    assert!(run.ok, "{}", run.stderr);
    assert_eq!(output_rows(&dir), 50);
    for rate in [7_999, 192_001] {
        let path = write(
            &dir,
            "odd-rate.wav",
            &wav_i16(&speech(rate, 1.0, 5).samples, rate, 1),
        );
        for extra in [&[][..], &["--realtime"][..]] {
            let run = synth_cli(&dir, &path, extra);
            assert!(!run.ok);
            assert!(
                run.stderr
                    .contains(&format!("unsupported sample rate {rate} Hz")),
                "{}",
                run.stderr
            );
        }
    }
}

#[test]
fn six_channels_are_mixed_to_mono() {
    let voice = speech(16_000, 4.0, 6).samples;
    let mut interleaved = Vec::with_capacity(voice.len() * 6);
    for &x in &voice {
        // Centre, left and right carry the voice; surrounds and LFE are quiet or silent.
        interleaved.extend_from_slice(&[x, x, x, 0.0, 0.01, -0.01]);
    }
    let audio = decode_bytes(&wav_f32(&interleaved, 16_000, 6), Some("wav")).expect("6 ch");
    assert_eq!(audio.samples.len(), voice.len());
    for (m, x) in audio.samples.iter().zip(&voice) {
        assert!((m - x / 2.0).abs() < 1e-6);
    }
    let dir = model_dir();
    let path = write(&dir, "six.wav", &wav_i16(&interleaved, 16_000, 6));
    let run = synth_cli(&dir, &path, &[]);
    assert!(run.ok, "{}", run.stderr);
    assert_eq!(output_rows(&dir), 100);
}

/// A 16-bit mono WAV header whose data chunk claims `data_len` bytes.
fn header_claiming(rate: u32, data_len: u32) -> Vec<u8> {
    let mut wav = wav_i16(&[], rate, 1);
    wav[40..44].copy_from_slice(&data_len.to_le_bytes());
    wav[4..8].copy_from_slice(&(36u32.saturating_add(data_len)).to_le_bytes());
    wav
}

#[test]
fn two_hour_headers_are_checked_before_anything_is_allocated() {
    // Two hours at 8 kHz, 16 bit: 115 MB announced, one second present.
    let two_hours = 2 * 3600 * 8_000 * 2;
    let mut wav = header_claiming(8_000, two_hours);
    wav.extend(wav_i16(&speech(8_000, 1.0, 7).samples, 8_000, 1)[44..].iter());
    match decode_bytes(&wav, Some("wav")) {
        Err(AudioError::Truncated {
            declared_frames: 57_600_000,
            readable_frames: 8_000,
        }) => {}
        other => panic!("expected a truncation error, got {other:?}"),
    }
    // Five hours (over the four-hour limit) at 48 kHz: refused from the header alone.
    let started = Instant::now();
    let five_hours = header_claiming(48_000, 5 * 3600 * 48_000 * 2);
    assert!(matches!(
        decode_bytes(&five_hours, Some("wav")),
        Err(AudioError::TooLong { .. })
    ));
    assert!(started.elapsed() < Duration::from_millis(100));
    // A writer that could not seek back leaves the length unknown: the file is read to its end.
    let mut streamed = header_claiming(8_000, u32::MAX);
    streamed.extend(wav_i16(&speech(8_000, 1.0, 7).samples, 8_000, 1)[44..].iter());
    assert_eq!(
        decode_bytes(&streamed, Some("wav"))
            .expect("streamed")
            .samples
            .len(),
        8_000
    );
}

/// The stand-in for the two-hour file in the normal test run: ten minutes at 8 kHz decode,
/// synthesise offline and in real time, and the track has exactly one face per 40 ms.
#[test]
fn ten_minutes_at_8_khz_go_through() {
    let dir = TempDir::new("ten-minutes");
    // One minute repeated ten times: generating the signal costs more than analysing it.
    let minute = speech(8_000, 60.0, 8).samples;
    let samples: Vec<f32> = minute
        .iter()
        .copied()
        .cycle()
        .take(minute.len() * 10)
        .collect();
    let path = write(&dir, "long.wav", &wav_i16(&samples, 8_000, 1));
    let audio = decode_file(&path).expect("decode 10 min");
    assert_eq!(audio.samples.len(), 4_800_000);
    assert_sane(&offline(&audio.samples, 8_000).expect("offline"), 15_000);
    assert_sane(&live(&audio.samples, 8_000), 15_000);
}

/// Peak resident memory of finished child processes, in MiB.
fn children_max_rss_mib() -> f64 {
    // SAFETY: getrusage only writes into the zeroed struct it is given.
    let usage = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_CHILDREN, &mut u);
        u
    };
    usage.ru_maxrss as f64 / 1024.0
}

/// The real two-hour file: 8 kHz, 16 bit, 115 MB in the temp dir, through `lipsync synth`
/// offline (exact) and in real time. Run with `cargo test --release --test robustness_inputs --
/// --ignored --nocapture two_hour`.
#[test]
#[ignore]
fn two_hour_file_through_the_command_line() {
    let dir = model_dir();
    let path = dir.join("two-hours.wav");
    {
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 8_000,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::create(&path, spec).expect("create");
        // Twelve different ten-minute stretches, so the file is not one loop of a short clip.
        for part in 0..12 {
            for x in speech(8_000, 600.0, 100 + part).samples {
                w.write_sample((x * 32767.0) as i16).expect("write");
            }
        }
        w.finalize().expect("finalize");
    }
    for extra in [&[][..], &["--realtime"][..]] {
        let started = Instant::now();
        let run = lipsync_long(&dir, &path, extra);
        assert!(run.ok, "{}", run.stderr);
        assert_eq!(output_rows(&dir), 180_000);
        println!(
            "two-hour file {extra:?}: {:.1} s, peak RSS of lipsync so far {:.0} MiB; {}",
            started.elapsed().as_secs_f64(),
            children_max_rss_mib(),
            run.stdout.trim()
        );
    }
}

fn lipsync_long(dir: &TempDir, input: &Path, extra: &[&str]) -> CliRun {
    let model = dir.join("model.lsm");
    let out = dir.join("out.csv");
    let mut args = vec![
        "synth",
        input.to_str().expect("utf-8"),
        "--model",
        model.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    lipsync(&args, Duration::from_secs(1_800))
}

#[test]
fn a_truncated_wav_is_refused_with_the_numbers() {
    let full = wav_i16(&speech(16_000, 2.0, 9).samples, 16_000, 1);
    let cut = &full[..full.len() / 2];
    match decode_bytes(cut, Some("wav")) {
        Err(AudioError::Truncated {
            declared_frames: 32_000,
            readable_frames,
        }) => assert!((15_000..17_000).contains(&readable_frames)),
        other => panic!("expected a truncation error, got {other:?}"),
    }
    // Cut inside the header too: still an error, never a panic.
    for len in [1, 4, 11, 12, 20, 36, 43] {
        assert!(
            decode_bytes(&full[..len], Some("wav")).is_err(),
            "{len} bytes"
        );
    }
    let dir = model_dir();
    let run = synth_cli(&dir, &write(&dir, "cut.wav", cut), &[]);
    assert!(
        !run.ok && run.stderr.contains("truncated"),
        "{}",
        run.stderr
    );
}

/// Found by fuzzing (fuzz/fuzz_targets/wav_decoder.rs): 85 bytes whose FLAC picture block
/// claimed 2.8 GB, which symphonia allocated before reading.
#[test]
fn a_flac_picture_claiming_gigabytes_is_refused_before_allocating() {
    let bytes: [u8; 85] = [
        82, 73, 142, 1, 102, 76, 97, 67, 6, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166,
        166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166,
        166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166, 166,
        166, 166, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 43, 248, 109, 255, 255, 255, 255, 102, 109, 0, 0,
        0, 0, 1, 0, 0, 255,
    ];
    match decode_bytes(&bytes, Some("wav")) {
        Err(AudioError::Malformed(why)) => assert!(why.contains("FLAC metadata block"), "{why}"),
        other => panic!("expected a malformed-FLAC error, got {other:?}"),
    }
}

/// Found by fuzzing: junk bytes, then a WAV whose sample rate is 0. The WAV fast path does not
/// see it (the file does not start with RIFF); symphonia's scan finds it and used to panic.
#[test]
fn a_wav_with_rate_zero_behind_junk_is_an_error_not_a_panic() {
    let mut wav = wav_i16(&[0.1, 0.2, 0.3, 0.4], 16_000, 1);
    wav[24..28].copy_from_slice(&0u32.to_le_bytes());
    let mut bytes = b"RI\x8e\x01}\x00\x00".to_vec();
    bytes.extend_from_slice(&wav);
    for hint in [Some("wav"), None] {
        match decode_bytes(&bytes, hint) {
            Err(AudioError::Malformed(why)) => assert!(why.contains("gave up"), "{why}"),
            other => panic!("expected a malformed-stream error, got {other:?}"),
        }
    }
    let dir = model_dir();
    let run = synth_cli(&dir, &write(&dir, "junk.wav", &bytes), &[]);
    assert!(
        !run.ok && run.stderr.contains("malformed audio"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_text_file_renamed_wav_is_not_audio() {
    let text = b"id,speaker,language\nthis is not audio at all\n".repeat(40);
    assert!(matches!(
        decode_bytes(&text, Some("wav")),
        Err(AudioError::NotAudio)
    ));
    let dir = model_dir();
    let run = synth_cli(&dir, &write(&dir, "notes.wav", &text), &[]);
    assert!(
        !run.ok && run.stderr.contains("not an audio file"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_model_of_a_newer_version_is_refused() {
    let mut bytes = tiny_model_bytes().to_vec();
    bytes[4..6].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert_eq!(
        from_bytes(&bytes),
        Err(ModelError::NewerVersion {
            found: FORMAT_VERSION + 1,
            supported: FORMAT_VERSION
        })
    );
    let dir = model_dir();
    std::fs::write(dir.join("model.lsm"), &bytes).expect("write");
    let input = write(
        &dir,
        "in.wav",
        &wav_i16(&speech(16_000, 1.0, 1).samples, 16_000, 1),
    );
    let run = synth_cli(&dir, &input, &[]);
    assert!(!run.ok);
    assert!(
        run.stderr.contains("newer than this build supports"),
        "{}",
        run.stderr
    );
}

#[test]
fn corrupted_models_are_refused() {
    let good = tiny_model_bytes();
    let mut flipped = good.to_vec();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x40;
    assert!(matches!(
        from_bytes(&flipped),
        Err(ModelError::Corrupted { .. })
    ));
    assert!(matches!(
        from_bytes(&good[..good.len() - 1]),
        Err(ModelError::Truncated { .. })
    ));
    assert_eq!(from_bytes(b"RIFF....WAVE"), Err(ModelError::NotAModel));
    // A garbage payload with a correct checksum: the decoder says so, it does not panic.
    let payload = vec![0xFFu8; 64];
    let mut forged = b"LSM\x1a".to_vec();
    forged.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    forged.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    forged.extend_from_slice(&payload);
    forged.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    assert!(matches!(from_bytes(&forged), Err(ModelError::Decode(_))));

    let dir = model_dir();
    std::fs::write(dir.join("model.lsm"), &flipped).expect("write");
    let input = write(
        &dir,
        "in.wav",
        &wav_i16(&speech(16_000, 1.0, 1).samples, 16_000, 1),
    );
    let run = synth_cli(&dir, &input, &[]);
    assert!(
        !run.ok && run.stderr.contains("corrupted"),
        "{}",
        run.stderr
    );
    let inspect = lipsync(
        &["inspect", dir.join("model.lsm").to_str().expect("utf-8")],
        Duration::from_secs(10),
    );
    assert!(!inspect.ok && inspect.stderr.contains("corrupted"));
}

fn validate_cli(dir: &Path) -> CliRun {
    lipsync(
        &["validate", dir.to_str().expect("utf-8")],
        Duration::from_secs(60),
    )
}

fn edit(path: &Path, f: impl FnOnce(Vec<&str>) -> Vec<String>) {
    let text = std::fs::read_to_string(path).expect("read");
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(path, f(lines).join("\n") + "\n").expect("write");
}

#[test]
fn corpus_with_missing_rows_is_reported_by_file_and_line() {
    let dir = TempDir::new("corpus-missing");
    write_corpus(dir.path(), 3);
    assert!(validate_cli(dir.path()).ok);
    // The face track of clip01 loses its last 10 frames.
    edit(&dir.join("clip01.csv"), |l| {
        l[..l.len() - 10].iter().map(|s| s.to_string()).collect()
    });
    // The index names a clip whose files do not exist.
    edit(&dir.join("index.csv"), |l| {
        let mut v: Vec<String> = l.iter().map(|s| s.to_string()).collect();
        v.push("ghost,s1,en,,1.0,train".into());
        v
    });
    let run = validate_cli(dir.path());
    assert!(!run.ok);
    assert!(
        run.stdout
            .contains("clip01.csv: 90 face frames, but clip01.wav holds 4.000 s"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout.contains("ghost.csv: cannot read"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout.contains("ghost.wav: cannot read"),
        "{}",
        run.stdout
    );
    let train = lipsync(
        &[
            "train",
            "--corpus",
            dir.path().to_str().expect("utf-8"),
            "--out",
            dir.join("m.lsm").to_str().expect("utf-8"),
        ],
        Duration::from_secs(60),
    );
    assert!(!train.ok);
    assert!(
        train.stderr.contains("clip01.csv") || train.stderr.contains("ghost"),
        "{}",
        train.stderr
    );
}

#[test]
fn corpus_with_extra_rows_is_reported_by_file_and_line() {
    let dir = TempDir::new("corpus-extra");
    write_corpus(dir.path(), 3);
    // Ten frames too many in clip00's track.
    edit(&dir.join("clip00.csv"), |l| {
        let mut v: Vec<String> = l.iter().map(|s| s.to_string()).collect();
        let last = v[v.len() - 1].clone();
        let rest = last
            .split_once(',')
            .map(|(_, r)| r.to_string())
            .unwrap_or_default();
        for k in 100..110 {
            v.push(format!("{k},{rest}"));
        }
        v
    });
    // The index repeats a clip, and has a row with a field too many.
    edit(&dir.join("index.csv"), |l| {
        let mut v: Vec<String> = l.iter().map(|s| s.to_string()).collect();
        v.push(l[2].to_string());
        v.push(format!("{},surplus", l[3]));
        v
    });
    let run = validate_cli(dir.path());
    assert!(!run.ok);
    assert!(
        run.stdout.contains("clip00.csv: 110 face frames"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout
            .contains("index.csv:5: duplicate id \"clip01\" (first on line 3)"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout.contains("index.csv:6: unreadable row"),
        "{}",
        run.stdout
    );
}
