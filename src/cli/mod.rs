//! Command-line interface (native only): `lipsync train | synth | eval | inspect | validate`.

mod eval_cmd;
mod options;
mod progress;
mod synth_cmd;
mod train_cmd;

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Voice-driven lip sync with sub-sequence HMMs.
#[derive(Parser, Debug)]
#[command(name = "lipsync", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Train a model from a corpus directory.
    Train(train_cmd::TrainArgs),
    /// Synthesise a face track from an audio file.
    Synth(synth_cmd::SynthArgs),
    /// Score a model (and the baselines) on a corpus's held-out clips.
    Eval(eval_cmd::EvalArgs),
    /// Print what a model file holds.
    Inspect {
        /// Model file (.lsm).
        model: PathBuf,
    },
    /// Check a corpus directory and list every problem with file and line.
    Validate {
        /// Corpus directory.
        corpus: PathBuf,
    },
}

/// An error for the user: printed as one message.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Anything with a message (exit code 1).
    #[error("{0}")]
    Message(String),
    /// Options that cannot be used as given (exit code 2, as clap's own usage errors).
    #[error("{0}")]
    Usage(String),
}

impl CliError {
    pub(crate) fn at(path: &Path, e: impl std::fmt::Display) -> Self {
        CliError::Message(format!("{}: {e}", path.display()))
    }
}

pub(crate) fn read_model(path: &Path) -> Result<crate::model::Model, CliError> {
    let bytes = std::fs::read(path).map_err(|e| CliError::at(path, e))?;
    crate::model::from_bytes(&bytes).map_err(|e| CliError::at(path, e))
}

fn inspect(path: &Path) -> Result<(), CliError> {
    let bytes = std::fs::read(path).map_err(|e| CliError::at(path, e))?;
    let model = crate::model::from_bytes(&bytes).map_err(|e| CliError::at(path, e))?;
    println!(
        "model        {} ({} bytes, format version {})",
        path.display(),
        bytes.len(),
        // The file's own version (from_bytes has checked the header), not this build's.
        u16::from_le_bytes([bytes[4], bytes[5]])
    );
    println!("corpus       {}", model.provenance.corpus);
    println!(
        "voiced faces {}   windows {}",
        model.provenance.voiced_frames, model.provenance.windows
    );
    let sizes: Vec<String> = model
        .codebooks
        .iter()
        .map(|c| c.len().to_string())
        .collect();
    println!(
        "codebooks    {} (groups E | c1-5 | c6-12 | dc1-6 | ddc1-6)",
        sizes.join(" / ")
    );
    println!("face states  {}", model.states.len());
    println!(
        "sequences    {} x {} sub-sequences",
        model.sequences.len(),
        crate::model::SUBSEQUENCES
    );
    let units = model.units.groups.first().map_or(0, |g| g.units());
    println!(
        "HMMs         {} units x {} groups = {}",
        units,
        model.units.groups.len(),
        units * model.units.groups.len()
    );
    println!("end in last  {}", model.units.must_end_in_last);
    println!(
        "closed mouth lip height <= {:.4}",
        model.layout.closed_lip_height
    );
    if let Some((x, y)) = model.layout.nose_tip {
        println!("nose tip     ({x:.3}, {y:.3})");
    }
    let heights: Vec<f32> = model.states.iter().map(|s| s.lip_height()).collect();
    let (lo, hi) = heights
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &h| (a.min(h), b.max(h)));
    println!("state lip heights {lo:.3} .. {hi:.3}");
    println!(
        "front end    {}",
        serde_json::to_string(&model.frontend).unwrap_or_default()
    );
    println!("training     {}", model.provenance.settings_json);
    let settings: Option<crate::training::TrainSettings> =
        serde_json::from_str(&model.provenance.settings_json).ok();
    let face_maps = settings
        .as_ref()
        .map(|s| s.face_maps.clone())
        .unwrap_or_default();
    for m in &face_maps {
        println!("{}", describe_face_map(m));
    }
    match settings.and_then(|s| s.augment) {
        Some(a) => println!(
            "augmented    {} copies per clip, seed {}: {}",
            a.copies,
            a.seed,
            serde_json::to_string(&a).unwrap_or_default()
        ),
        None => println!("augmented    no"),
    }
    Ok(())
}

/// One `lipsync inspect` line per corpus of a mix: how its faces meet the common face.
fn describe_face_map(m: &crate::training::FaceMap) -> String {
    let head = format!(
        "face map     {}: weight {}, {} clips",
        m.corpus, m.weight, m.clips
    );
    if m.is_identity() {
        return format!("{head}; the reference (the model's face)");
    }
    let [lx, ly, jx, jy] = m.scale;
    format!(
        "{head}; rest lip width {:.3} -> {:.3}, lip height {:.3} -> {:.3}; \
         movement x {lx:.2} / y {ly:.2} (lips), x {jx:.2} / y {jy:.2} (jaw)",
        m.neutral.lip_width(),
        m.target.lip_width(),
        m.neutral.lip_height(),
        m.target.lip_height()
    )
}

fn validate(dir: &Path) -> Result<(), CliError> {
    let report = crate::corpus::validate_corpus(dir).map_err(|e| CliError::at(dir, e))?;
    for p in &report.problems {
        println!("{p}");
    }
    if report.is_valid() {
        println!("{}: valid", dir.display());
        Ok(())
    } else {
        Err(CliError::Message(format!(
            "{}: {} problems",
            dir.display(),
            report.problems.len()
        )))
    }
}

/// Entry point of the `lipsync` binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Train(a) => train_cmd::run(a),
        Command::Synth(a) => synth_cmd::run(a),
        Command::Eval(a) => eval_cmd::run(a),
        Command::Inspect { model } => inspect(&model),
        Command::Validate { corpus } => validate(&corpus),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                CliError::Usage(_) => ExitCode::from(2),
                CliError::Message(_) => ExitCode::FAILURE,
            }
        }
    }
}
