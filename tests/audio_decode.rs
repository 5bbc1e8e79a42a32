//! Audio decoding: every WAV flavour through hound, other containers through symphonia, and the
//! typed errors for broken input.
#![cfg(not(target_arch = "wasm32"))]

#[path = "common/prerequisite.rs"]
mod prerequisite;

use std::f32::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use lipsync_hmm::audio::{decode_bytes, decode_file, AudioError, MAX_SECONDS};

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("lipsync-audio-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tone(rate: u32, seconds: f32, hz: f32, amplitude: f32) -> Vec<f32> {
    let n = (rate as f32 * seconds) as usize;
    (0..n)
        .map(|i| amplitude * (2.0 * PI * hz * i as f32 / rate as f32).sin())
        .collect()
}

/// Writes interleaved channels with hound; each channel gets its own signal.
fn wav_bytes(spec: hound::WavSpec, channels: &[Vec<f32>]) -> Vec<u8> {
    let mut cursor = std::io::Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
        for i in 0..channels[0].len() {
            for ch in channels {
                let v = ch[i];
                match (spec.sample_format, spec.bits_per_sample) {
                    (hound::SampleFormat::Float, _) => w.write_sample(v).unwrap(),
                    (hound::SampleFormat::Int, 8) => w.write_sample(quantise(v, 8) as i8).unwrap(),
                    (hound::SampleFormat::Int, 16) => {
                        w.write_sample(quantise(v, 16) as i16).unwrap()
                    }
                    (hound::SampleFormat::Int, bits) => {
                        w.write_sample(quantise(v, bits) as i32).unwrap()
                    }
                }
            }
        }
        w.finalize().unwrap();
    }
    cursor.into_inner()
}

/// Full scale is 2^(bits-1), as the decoder assumes.
fn quantise(v: f32, bits: u16) -> i64 {
    let full = (1i64 << (bits - 1)) as f64;
    ((f64::from(v) * full).round() as i64).clamp(-(1i64 << (bits - 1)), (1i64 << (bits - 1)) - 1)
}

fn spec(channels: u16, rate: u32, bits: u16, float: bool) -> hound::WavSpec {
    hound::WavSpec {
        channels,
        sample_rate: rate,
        bits_per_sample: bits,
        sample_format: if float {
            hound::SampleFormat::Float
        } else {
            hound::SampleFormat::Int
        },
    }
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "lengths differ");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn every_pcm_depth_and_float_decodes_to_the_written_signal() {
    let signal = tone(16_000, 0.25, 440.0, 0.8);
    for (bits, float, tolerance) in [
        (8, false, 0.5 / 128.0 + 1e-6),
        (16, false, 0.5 / 32768.0 + 1e-7),
        (24, false, 1e-6),
        (32, false, 1e-6),
        (32, true, 0.0),
    ] {
        let bytes = wav_bytes(spec(1, 16_000, bits, float), std::slice::from_ref(&signal));
        let audio = decode_bytes(&bytes, Some("wav")).unwrap();
        assert_eq!(audio.sample_rate, 16_000);
        let err = max_abs_diff(&audio.samples, &signal);
        assert!(
            err <= tolerance,
            "{bits}-bit float={float}: max error {err}"
        );
    }
}

#[test]
fn stereo_is_mixed_to_mono_by_averaging() {
    let left = tone(44_100, 0.1, 300.0, 0.6);
    let right = tone(44_100, 0.1, 1000.0, 0.3);
    let bytes = wav_bytes(spec(2, 44_100, 32, true), &[left.clone(), right.clone()]);
    let audio = decode_bytes(&bytes, None).unwrap();
    assert_eq!(audio.sample_rate, 44_100);
    let expected: Vec<f32> = left
        .iter()
        .zip(&right)
        .map(|(l, r)| (l + r) / 2.0)
        .collect();
    assert!(max_abs_diff(&audio.samples, &expected) < 1e-6);
    assert!((audio.seconds() - 0.1).abs() < 1e-3);
}

#[test]
fn six_channels_at_48k_keep_their_length_and_rate() {
    let channels: Vec<Vec<f32>> = (0..6)
        .map(|c| tone(48_000, 0.05, 200.0 * (c + 1) as f32, 0.1))
        .collect();
    let bytes = wav_bytes(spec(6, 48_000, 24, false), &channels);
    let audio = decode_bytes(&bytes, Some("wav")).unwrap();
    assert_eq!(audio.sample_rate, 48_000);
    assert_eq!(audio.samples.len(), 2400);
}

/// A hand-made WAV header (hound cannot write these on purpose-broken or f64 files).
fn raw_wav(
    format_tag: u16,
    channels: u16,
    rate: u32,
    bits: u16,
    data: &[u8],
    declared_data: u32,
) -> Vec<u8> {
    let block_align = channels * bits / 8;
    let mut b = Vec::new();
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&36u32.wrapping_add(declared_data).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes());
    b.extend_from_slice(&format_tag.to_le_bytes());
    b.extend_from_slice(&channels.to_le_bytes());
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * u32::from(block_align)).to_le_bytes());
    b.extend_from_slice(&block_align.to_le_bytes());
    b.extend_from_slice(&bits.to_le_bytes());
    b.extend_from_slice(b"data");
    b.extend_from_slice(&declared_data.to_le_bytes());
    b.extend_from_slice(data);
    b
}

#[test]
fn float64_wav_goes_through_the_fallback_decoder() {
    let signal: Vec<f64> = tone(8000, 0.1, 500.0, 0.5)
        .iter()
        .map(|&v| f64::from(v))
        .collect();
    let data: Vec<u8> = signal.iter().flat_map(|v| v.to_le_bytes()).collect();
    let bytes = raw_wav(3, 1, 8000, 64, &data, data.len() as u32);
    let audio = decode_bytes(&bytes, Some("wav")).unwrap();
    assert_eq!(audio.sample_rate, 8000);
    let expected: Vec<f32> = signal.iter().map(|&v| v as f32).collect();
    assert!(max_abs_diff(&audio.samples, &expected) < 1e-6);
}

#[test]
fn truncated_wav_is_an_error_that_says_how_much_is_missing() {
    let signal = tone(16_000, 0.5, 440.0, 0.5);
    let mut bytes = wav_bytes(spec(1, 16_000, 16, false), std::slice::from_ref(&signal));
    let keep = bytes.len() - 2 * 3000;
    bytes.truncate(keep);
    match decode_bytes(&bytes, Some("wav")) {
        Err(AudioError::Truncated {
            declared_frames,
            readable_frames,
        }) => {
            assert_eq!(declared_frames, 8000);
            assert_eq!(readable_frames, 5000);
        }
        other => panic!("expected Truncated, got {other:?}"),
    }
}

#[test]
fn a_header_declaring_days_of_audio_is_refused_without_allocating() {
    // 16-bit mono at 8 kHz with a data chunk of ~4.3 GB declared: about 74 hours.
    let bytes = raw_wav(1, 1, 8000, 16, &[0u8; 64], u32::MAX - 1);
    match decode_bytes(&bytes, Some("wav")) {
        Err(AudioError::TooLong { seconds }) => assert!(seconds > MAX_SECONDS as f64),
        other => panic!("expected TooLong, got {other:?}"),
    }
}

#[test]
fn broken_headers_and_non_audio_get_their_own_errors() {
    assert!(matches!(decode_bytes(&[], None), Err(AudioError::Empty)));
    assert!(matches!(
        decode_bytes(b"frame,x48,y48\n0,1,2\n", Some("csv")),
        Err(AudioError::NotAudio)
    ));
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
        .collect();
    assert!(matches!(
        decode_bytes(&noise, None),
        Err(AudioError::NotAudio)
    ));
    let zero_channels = raw_wav(1, 0, 16_000, 16, &[0u8; 32], 32);
    assert!(matches!(
        decode_bytes(&zero_channels, None),
        Err(AudioError::ZeroChannels)
    ));
    let zero_rate = raw_wav(1, 1, 0, 16, &[0u8; 32], 32);
    assert!(matches!(
        decode_bytes(&zero_rate, None),
        Err(AudioError::ZeroSampleRate)
    ));
}

#[test]
fn nan_samples_are_reported_with_their_position() {
    let mut signal = tone(8000, 0.05, 300.0, 0.5);
    signal[123] = f32::NAN;
    let bytes = wav_bytes(spec(1, 8000, 32, true), &[signal]);
    match decode_bytes(&bytes, None) {
        Err(AudioError::NonFinite { frame, channel }) => {
            assert_eq!((frame, channel), (123, 0));
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn a_missing_file_names_its_path() {
    let err = decode_file(Path::new("/nonexistent/dir/clip.wav")).unwrap_err();
    assert!(matches!(err, AudioError::Io { .. }));
    assert!(
        err.to_string().contains("/nonexistent/dir/clip.wav"),
        "{err}"
    );
}

/// Correlation at the best of a few small shifts (codecs add a little delay).
fn best_correlation(a: &[f32], b: &[f32], max_shift: usize) -> f32 {
    let n = a.len().min(b.len()) - max_shift;
    (0..=max_shift)
        .flat_map(|s| [(s, 0), (0, s)])
        .map(|(sa, sb)| {
            let (x, y) = (&a[sa..sa + n], &b[sb..sb + n]);
            let dot: f32 = x.iter().zip(y).map(|(p, q)| p * q).sum();
            let nx: f32 = x.iter().map(|p| p * p).sum::<f32>().sqrt();
            let ny: f32 = y.iter().map(|q| q * q).sum::<f32>().sqrt();
            dot / (nx * ny)
        })
        .fold(f32::MIN, f32::max)
}

#[test]
fn flac_ogg_and_mp3_decode_to_the_encoded_tone() {
    if !prerequisite::require("flac_ogg_and_mp3_decode_to_the_encoded_tone", &["ffmpeg"]) {
        return;
    }
    let dir = TempDir::new("codecs");
    let signal = tone(44_100, 1.0, 440.0, 0.5);
    let source = dir.path("tone.wav");
    std::fs::write(
        &source,
        wav_bytes(
            spec(2, 44_100, 16, false),
            &[signal.clone(), signal.clone()],
        ),
    )
    .unwrap();
    for (ext, codec, min_corr) in [
        ("flac", "flac", 0.9999),
        ("ogg", "libvorbis", 0.99),
        ("mp3", "libmp3lame", 0.99),
    ] {
        let out = dir.path(&format!("tone.{ext}"));
        let status = Command::new("ffmpeg")
            .args(["-loglevel", "error", "-y", "-i"])
            .arg(&source)
            .args(["-c:a", codec])
            .arg(&out)
            .status()
            .unwrap();
        if !status.success() {
            prerequisite::missing(ext, &format!("this ffmpeg cannot encode with {codec}"));
            continue;
        }
        let audio = decode_file(&out).unwrap_or_else(|e| panic!("{ext}: {e}"));
        assert_eq!(audio.sample_rate, 44_100, "{ext}");
        // Lossy codecs pad the start and end by up to a few thousand samples.
        let len_error = (audio.samples.len() as i64 - signal.len() as i64).abs();
        assert!(len_error < 4000, "{ext}: {} samples", audio.samples.len());
        let corr = best_correlation(&audio.samples, &signal, 3000);
        assert!(corr > min_corr, "{ext}: correlation {corr}");
        // The content decides, not the extension.
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(
            decode_bytes(&bytes, Some("wav")).unwrap().samples.len(),
            audio.samples.len()
        );
    }
}

#[test]
fn truncated_flac_is_an_error() {
    if !prerequisite::require("truncated_flac_is_an_error", &["ffmpeg"]) {
        return;
    }
    let dir = TempDir::new("flac-cut");
    let source = dir.path("tone.wav");
    let signal = tone(16_000, 2.0, 440.0, 0.5);
    std::fs::write(&source, wav_bytes(spec(1, 16_000, 16, false), &[signal])).unwrap();
    let out = dir.path("tone.flac");
    let ok = Command::new("ffmpeg")
        .args(["-loglevel", "error", "-y", "-i"])
        .arg(&source)
        .arg(&out)
        .status()
        .unwrap()
        .success();
    assert!(ok, "ffmpeg failed to write FLAC");
    let mut bytes = std::fs::read(&out).unwrap();
    bytes.truncate(bytes.len() / 2);
    match decode_bytes(&bytes, Some("flac")) {
        Err(AudioError::Truncated {
            declared_frames,
            readable_frames,
        }) => {
            assert_eq!(declared_frames, 32_000);
            assert!(readable_frames < 24_000, "{readable_frames}");
        }
        other => panic!("expected Truncated, got {other:?}"),
    }
}

fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var_os("LIPSYNC_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    dir.is_dir().then_some(dir)
}

#[test]
fn real_grid_clips_decode_at_16k() {
    let Some(data) = shared_data() else {
        eprintln!("SKIP real_grid_clips_decode_at_16k: ../shared/data not found (set LIPSYNC_SHARED_DATA)");
        return;
    };
    let clips = data.join("grid_s1/clips");
    for id in ["s1_bbaf2n", "s1_swbo9s"] {
        let path = clips.join(format!("{id}.wav"));
        if !path.exists() {
            eprintln!("SKIP {id}: {} missing", path.display());
            continue;
        }
        let audio = decode_file(&path).unwrap();
        assert_eq!(audio.sample_rate, 16_000);
        assert!(
            (audio.seconds() - 2.98).abs() < 0.05,
            "{id}: {} s",
            audio.seconds()
        );
        let peak = audio.samples.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(peak > 0.05 && peak <= 1.0, "{id}: peak {peak}");
    }
}

#[test]
fn a_streamed_wav_with_unknown_length_decodes_to_the_end_of_the_file() {
    let signal = tone(16_000, 0.2, 440.0, 0.5);
    let data: Vec<u8> = signal
        .iter()
        .flat_map(|&v| (quantise(v, 16) as i16).to_le_bytes())
        .collect();
    for marker in [0u32, u32::MAX] {
        let bytes = raw_wav(1, 1, 16_000, 16, &data, marker);
        let audio =
            decode_bytes(&bytes, Some("wav")).unwrap_or_else(|e| panic!("{marker:#x}: {e}"));
        assert_eq!(
            audio.samples.len(),
            signal.len(),
            "length marker {marker:#x}"
        );
        assert!(max_abs_diff(&audio.samples, &signal) < 1e-4);
    }
}

#[test]
fn samples_padded_in_wider_containers_decode_like_packed_ones() {
    // WAVE_FORMAT_EXTENSIBLE: 24 valid bits stored in 32-bit containers, left-justified.
    let signal = tone(16_000, 0.1, 440.0, 0.5);
    let data: Vec<u8> = signal
        .iter()
        .flat_map(|&v| ((quantise(v, 24) as i32) << 8).to_le_bytes())
        .collect();
    let mut b = Vec::new();
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(4 + 48 + 8 + data.len() as u32).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&40u32.to_le_bytes());
    b.extend_from_slice(&0xFFFEu16.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&16_000u32.to_le_bytes());
    b.extend_from_slice(&64_000u32.to_le_bytes());
    b.extend_from_slice(&4u16.to_le_bytes());
    b.extend_from_slice(&32u16.to_le_bytes());
    b.extend_from_slice(&22u16.to_le_bytes());
    b.extend_from_slice(&24u16.to_le_bytes());
    b.extend_from_slice(&4u32.to_le_bytes());
    b.extend_from_slice(&[
        1, 0, 0, 0, 0, 0, 0x10, 0, 0x80, 0, 0, 0xAA, 0, 0x38, 0x9B, 0x71,
    ]);
    b.extend_from_slice(b"data");
    b.extend_from_slice(&(data.len() as u32).to_le_bytes());
    b.extend_from_slice(&data);
    let audio = decode_bytes(&b, Some("wav")).unwrap();
    assert_eq!(audio.samples.len(), signal.len());
    assert!(max_abs_diff(&audio.samples, &signal) < 1e-6);
}
