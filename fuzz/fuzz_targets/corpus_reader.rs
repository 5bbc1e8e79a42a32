//! Any bytes as a corpus index and a face track: `open_corpus`, `validate_corpus` and
//! `load_clip` answer with problems or clips, never a panic.
//!
//! The input is split at its first NUL byte: before it is `index.csv`, after it `a.csv`, the
//! track of clip `a`, whose audio `a.wav` is a fixed valid 1 s file.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use lipsync_hmm::corpus::{load_clip, open_corpus, validate_corpus};

fn corpus_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("lipsync-fuzz-corpus-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        std::fs::write(dir.join("a.wav"), one_second_wav()).expect("write a.wav");
        dir
    })
}

/// 1 s of a quiet 16-bit 16 kHz tone.
fn one_second_wav() -> Vec<u8> {
    let n = 16_000u32;
    let mut out = Vec::new();
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + 2 * n).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&16_000u32.to_le_bytes());
    out.extend_from_slice(&32_000u32.to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&(2 * n).to_le_bytes());
    for i in 0..n {
        let x = (f64::from(i) * 0.1).sin() * 3000.0;
        out.extend_from_slice(&(x as i16).to_le_bytes());
    }
    out
}

fuzz_target!(|data: &[u8]| {
    let dir = corpus_dir();
    let (index, track) = match data.iter().position(|&b| b == 0) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[][..]),
    };
    std::fs::write(dir.join("index.csv"), index).expect("write index");
    std::fs::write(dir.join("a.csv"), track).expect("write track");
    let _ = validate_corpus(dir);
    if let Ok(corpus) = open_corpus(dir) {
        for info in corpus.clips.iter().take(4) {
            if let Ok(clip) = load_clip(&corpus, info) {
                assert!(clip.faces.iter().all(|f| f.is_finite()));
            }
        }
    }
});
