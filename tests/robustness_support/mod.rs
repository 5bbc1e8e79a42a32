//! Shared by the robustness and soak tests: a temporary directory, WAV writing, a small
//! synthetic corpus and a small model trained on it (a second or less, cached per test binary).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use lipsync_hmm::audio::Audio;
use lipsync_hmm::corpus::{load_all, open_corpus, Clip};
use lipsync_hmm::face::FaceShape;
use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::model::{from_bytes, to_bytes, Model};
use lipsync_hmm::training::{train, SilentProgress, TrainSettings};

/// What one run of the command line did.
pub struct CliRun {
    /// Exit status 0.
    pub ok: bool,
    /// The exit code (`None` when killed by a signal).
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `lipsync` with a deadline, so a hang fails the test instead of stalling it; a panic
/// message on stderr fails it too.
pub fn lipsync(args: &[&str], deadline: Duration) -> CliRun {
    let mut child = Command::new(env!("CARGO_BIN_EXE_lipsync"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start lipsync");
    let started = Instant::now();
    loop {
        if child.try_wait().expect("poll lipsync").is_some() {
            break;
        }
        if started.elapsed() > deadline {
            let _ = child.kill();
            panic!("lipsync {args:?} still running after {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.wait_with_output().expect("collect lipsync output");
    let run = CliRun {
        ok: out.status.success(),
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    assert!(
        !run.stderr.contains("panicked"),
        "lipsync {args:?} panicked: {}",
        run.stderr
    );
    run
}

/// A directory under the system temp dir, removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "lipsync-robustness-{tag}-{}-{n}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        Self(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// 16-bit PCM WAV bytes of interleaved `samples` (clamped to [-1, 1]).
pub fn wav_i16(samples: &[f32], rate: u32, channels: u16) -> Vec<u8> {
    let spec = hound::WavSpec {
        channels,
        sample_rate: rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut out = std::io::Cursor::new(Vec::new());
    let mut w = hound::WavWriter::new(&mut out, spec).expect("wav writer");
    for &x in samples {
        w.write_sample((x.clamp(-1.0, 1.0) * 32767.0).round() as i16)
            .expect("write sample");
    }
    w.finalize().expect("finalize wav");
    out.into_inner()
}

/// 32-bit float WAV bytes of interleaved `samples`, written as they are (NaN included).
pub fn wav_f32(samples: &[f32], rate: u32, channels: u16) -> Vec<u8> {
    let data_len = (samples.len() * 4) as u32;
    let mut out = Vec::with_capacity(44 + samples.len() * 4);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data_len).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&3u16.to_le_bytes()); // IEEE float
    out.extend_from_slice(&channels.to_le_bytes());
    out.extend_from_slice(&rate.to_le_bytes());
    out.extend_from_slice(&(rate * 4 * u32::from(channels)).to_le_bytes());
    out.extend_from_slice(&(4 * channels).to_le_bytes());
    out.extend_from_slice(&32u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len.to_le_bytes());
    for &x in samples {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// A plausible face whose mouth opens by `open` (eye-corner units, 0 = closed).
pub fn face_with_opening(open: f32) -> FaceShape {
    let mut shape = FaceShape::default();
    let half_width = 0.3f32;
    for (slot, id) in lipsync_hmm::face::SHAPE_POINT_IDS.iter().enumerate() {
        let (x, y) = match *id {
            // Outer lip 48..59 around an ellipse, inner lip 60..67 inside it.
            48..=59 => {
                let t = f32::from(id - 48) / 12.0 * std::f32::consts::TAU;
                (
                    -half_width * t.cos(),
                    0.05 * t.sin() + 0.5 * open * t.sin().signum(),
                )
            }
            60..=67 => {
                let t = f32::from(id - 60) / 8.0 * std::f32::consts::TAU;
                (-0.8 * half_width * t.cos(), 0.5 * open * t.sin())
            }
            // Jaw 5..11 below the mouth, dropping with the opening.
            _ => {
                let u = (f32::from(*id) - 8.0) / 3.0;
                (0.5 * u, 0.35 + 0.6 * open - 0.1 * u * u)
            }
        };
        shape.xy[2 * slot] = x;
        shape.xy[2 * slot + 1] = y;
    }
    shape
}

/// Mouth opening that follows the loudness of each 40 ms of `samples`.
pub fn faces_for(samples: &[f32], rate: u32) -> Vec<FaceShape> {
    let per_face = rate as usize / 25;
    samples
        .chunks(per_face)
        .filter(|c| c.len() * 2 >= per_face)
        .map(|c| {
            let rms = (c.iter().map(|x| x * x).sum::<f32>() / c.len() as f32).sqrt();
            let db = 20.0 * rms.max(1e-6).log10();
            face_with_opening(((db + 50.0) / 40.0).clamp(0.0, 1.0) * 0.25)
        })
        .collect()
}

/// Writes one clip's `<id>.wav` and `<id>.csv`; returns its duration in seconds.
pub fn write_clip(dir: &Path, id: &str, samples: &[f32], rate: u32) -> f32 {
    std::fs::write(dir.join(format!("{id}.wav")), wav_i16(samples, rate, 1)).expect("write wav");
    let faces = faces_for(samples, rate);
    let mut csv = String::from("frame,");
    csv.push_str(&lipsync_hmm::corpus::coordinate_columns().join(","));
    csv.push('\n');
    for (k, f) in faces.iter().enumerate() {
        csv.push_str(&k.to_string());
        for v in f.xy {
            csv.push_str(&format!(",{v:.5}"));
        }
        csv.push('\n');
    }
    std::fs::write(dir.join(format!("{id}.csv")), csv).expect("write track");
    samples.len() as f32 / rate as f32
}

/// A valid corpus of `clips` speech-like clips of 4 s at 16 kHz, all `train` but the last.
pub fn write_corpus(dir: &Path, clips: usize) {
    let mut index = String::from("id,speaker,language,text,seconds,split\n");
    for c in 0..clips {
        let id = format!("clip{c:02}");
        let samples = speech_like(16_000, 4.0, 100 + c as u64);
        let seconds = write_clip(dir, &id, &samples, 16_000);
        let split = if c + 1 == clips { "test" } else { "train" };
        index.push_str(&format!("{id},s1,en,,{seconds:.3},{split}\n"));
    }
    std::fs::write(dir.join("index.csv"), index).expect("write index");
}

/// Settings small enough to train in well under a second.
pub fn tiny_settings() -> TrainSettings {
    TrainSettings {
        codebook_sizes: [8; 5],
        vq_max_samples: 4_000,
        kmeans_iterations: 8,
        face_states: 4,
        sequences: 6,
        cluster_windows: 400,
        min_windows: 3,
        max_windows: 30,
        ..TrainSettings::default()
    }
}

fn train_tiny() -> Vec<u8> {
    let dir = TempDir::new("tiny-model");
    write_corpus(dir.path(), 6);
    let corpus = open_corpus(dir.path()).expect("open synthetic corpus");
    let clips: Vec<Clip> =
        load_all(&corpus, Some(lipsync_hmm::corpus::Split::Train), |_, _| {}).expect("load");
    let (model, _) = train(&clips, "synthetic", &tiny_settings(), &SilentProgress).expect("train");
    to_bytes(&model, true).expect("serialise")
}

/// The bytes of a small model trained on the synthetic corpus (trained once per test binary).
pub fn tiny_model_bytes() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(train_tiny)
}

/// The small model, parsed.
pub fn tiny_model() -> Model {
    from_bytes(tiny_model_bytes()).expect("tiny model parses")
}

/// Mono audio of the speech-like signal.
pub fn speech(rate: u32, seconds: f32, seed: u64) -> Audio {
    Audio {
        samples: speech_like(rate, seconds, seed),
        sample_rate: rate,
    }
}
