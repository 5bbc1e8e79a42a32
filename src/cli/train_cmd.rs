//! `lipsync train`.

use super::progress::Bars;
use super::{options, CliError};
use crate::corpus::{load_all, open_corpus, Clip, Split};
use crate::training::mix::{check_weight, weighted_selection};
use crate::training::{train_mix, MixPart, TrainSettings};
use clap::Args;
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};

/// Arguments of `lipsync train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Corpus directory, optionally `DIR:WEIGHT` (the share of its training clips used, evenly
    /// spaced; above 1 repeats clips); repeat to train on several corpora together, their faces
    /// mapped onto the first one's.
    #[arg(long, required = true, value_name = "DIR[:WEIGHT]", value_parser = weighted_corpus)]
    corpus: Vec<WeightedCorpus>,
    /// Where to write the model (.lsm).
    #[arg(long)]
    out: PathBuf,
    /// JSON file with training settings (any subset of fields; flags below override it).
    #[arg(long)]
    settings: Option<PathBuf>,
    /// Codebook size for all five feature groups.
    #[arg(long)]
    codebook: Option<usize>,
    /// Number of face states.
    #[arg(long)]
    states: Option<usize>,
    /// Number of face sequences.
    #[arg(long)]
    sequences: Option<usize>,
    /// Windows used to cluster sequences.
    #[arg(long)]
    cluster_windows: Option<usize>,
    /// Weight of face shapes in the sequence distance.
    #[arg(long, value_parser = options::non_negative)]
    face_weight: Option<f32>,
    /// Weight of acoustics in the sequence distance.
    #[arg(long, value_parser = options::non_negative)]
    acoustic_weight: Option<f32>,
    /// RMS landmark distance (eye-corner units) for a window to train a sequence.
    #[arg(long, value_parser = options::non_negative)]
    similarity: Option<f32>,
    /// Most windows per sequence.
    #[arg(long)]
    max_windows: Option<usize>,
    /// Seed of all random choices.
    #[arg(long)]
    seed: Option<u64>,
    /// A face frame is voiced (and trains) when at least this many of its 4 acoustic frames are
    /// above the silence threshold (default 2).
    #[arg(long, value_parser = options::voiced_min)]
    voiced_min: Option<usize>,
    /// Also train on augmented copies of the clips: a comma-separated list of tempo, pitch,
    /// vtlp, reverb, eq, lowcut, highcut, noise, level, or `all` (ranges and probabilities from
    /// the settings file's `augment`, else the defaults in docs/training.md).
    #[arg(long, value_delimiter = ',')]
    augment: Option<Vec<String>>,
    /// Augmented copies of every clip (with --augment or the settings file's `augment`).
    #[arg(long)]
    augment_copies: Option<usize>,
    /// Seed of the augmentation (with --augment or the settings file's `augment`).
    #[arg(long)]
    augment_seed: Option<u64>,
    /// With augmentation: the parts of the model fitted on the original clips only, a
    /// comma-separated list of codebooks, offline (the offline refiner), live (the real-time
    /// refiner and the provisional faces), priors (the stream priors of a cold start), or
    /// `none` (default: codebooks).
    #[arg(long, value_delimiter = ',')]
    fit_on_originals: Option<Vec<String>>,
    /// Front end: divide the features by their per-stream standard deviations as well as
    /// subtracting their means (cepstral mean and variance normalisation; model format 4).
    #[arg(long)]
    normalise_variance: bool,
    /// With several corpora: scale each corpus's movements onto the first one's by one factor
    /// per region (`uniform`, the default) or per axis (`axes`).
    #[arg(long, value_enum)]
    face_scale: Option<FaceScaleArg>,
    /// Do not fit the refiners (the paper's model has none).
    #[arg(long)]
    no_refine: bool,
    /// Store exact f32 emission tables instead of 8-bit levels.
    #[arg(long)]
    exact_tables: bool,
    /// Also write the training summary as JSON here.
    #[arg(long)]
    summary: Option<PathBuf>,
}

/// `--face-scale`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum FaceScaleArg {
    Axes,
    Uniform,
}

/// A `--corpus` of `lipsync train`: a directory and its weight.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightedCorpus {
    dir: PathBuf,
    weight: f32,
}

/// `DIR` or `DIR:WEIGHT`. A suffix after the last `:` that is not a number is part of the path.
fn weighted_corpus(text: &str) -> Result<WeightedCorpus, String> {
    if let Some((dir, w)) = text.rsplit_once(':') {
        if let Ok(weight) = w.trim().parse::<f32>() {
            check_weight(weight)?;
            if dir.is_empty() {
                return Err(format!("{text}: no corpus directory before the weight"));
            }
            return Ok(WeightedCorpus {
                dir: PathBuf::from(dir),
                weight,
            });
        }
    }
    Ok(WeightedCorpus {
        dir: PathBuf::from(text),
        weight: 1.0,
    })
}

fn corpus_name(dir: &Path) -> String {
    dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The training clips of a mix, which corpus each came from, and the corpora.
struct LoadedMix {
    clips: Vec<Clip>,
    origin: Vec<usize>,
    parts: Vec<MixPart>,
}

/// The training clips of every corpus at its weight.
fn load_mix(corpora: &[WeightedCorpus]) -> Result<LoadedMix, CliError> {
    let (mut clips, mut origin, mut parts) = (Vec::new(), Vec::new(), Vec::new());
    for (k, c) in corpora.iter().enumerate() {
        let (loaded, _) = load_split(std::slice::from_ref(&c.dir), Split::Train)?;
        let keep = weighted_selection(loaded.len(), c.weight);
        if c.weight != 1.0 {
            eprintln!(
                "{}: weight {}: {} of {} clips",
                c.dir.display(),
                c.weight,
                keep.len(),
                loaded.len()
            );
        }
        parts.push(MixPart {
            name: corpus_name(&c.dir),
            weight: c.weight,
            available: loaded.len(),
        });
        origin.extend(std::iter::repeat_n(k, keep.len()));
        clips.extend(keep.into_iter().map(|i| loaded[i].clone()));
    }
    Ok(LoadedMix {
        clips,
        origin,
        parts,
    })
}

pub(crate) fn load_split(dirs: &[PathBuf], split: Split) -> Result<(Vec<Clip>, String), CliError> {
    let mut clips = Vec::new();
    let mut names = Vec::new();
    for dir in dirs {
        let corpus = open_corpus(dir).map_err(|e| CliError::at(dir, e))?;
        let total = corpus.clips_in(split).count() as u64;
        let bar = ProgressBar::new(total).with_message(format!("loading {}", dir.display()));
        let loaded =
            load_all(&corpus, Some(split), |_, _| bar.inc(1)).map_err(|e| CliError::at(dir, e))?;
        bar.finish_and_clear();
        eprintln!("{}: {} {split} clips", dir.display(), loaded.len());
        clips.extend(loaded);
        names.push(corpus_name(dir));
    }
    Ok((clips, names.join("+")))
}

fn settings_from(args: &TrainArgs) -> Result<TrainSettings, CliError> {
    let mut s = match &args.settings {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| CliError::at(p, e))?;
            // A misspelt key would silently train with the default: refused like a bad flag.
            serde_json::from_str(&text)
                .map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))?
        }
        None => TrainSettings::default(),
    };
    if let Some(k) = args.codebook {
        s.codebook_sizes = [k; 5];
    }
    macro_rules! set {
        ($field:ident, $arg:ident) => {
            if let Some(v) = args.$arg {
                s.$field = v;
            }
        };
    }
    set!(face_states, states);
    set!(sequences, sequences);
    set!(cluster_windows, cluster_windows);
    set!(face_weight, face_weight);
    set!(acoustic_weight, acoustic_weight);
    set!(similarity_threshold, similarity);
    set!(max_windows, max_windows);
    set!(seed, seed);
    set!(voiced_min, voiced_min);
    if let Some(names) = &args.augment {
        let names: Vec<&str> = names.iter().map(|n| n.trim()).collect();
        let base = s.augment.take().unwrap_or_default();
        s.augment = Some(
            base.only(&names)
                .map_err(|e| CliError::Usage(format!("--augment: {e}")))?,
        );
    }
    match (&mut s.augment, args.augment_copies, args.augment_seed) {
        (Some(a), copies, seed) => {
            a.copies = copies.unwrap_or(a.copies);
            a.seed = seed.unwrap_or(a.seed);
        }
        (None, None, None) => {}
        (None, _, _) => return Err(CliError::Usage(
            "--augment-copies and --augment-seed need --augment or a settings file with `augment`"
                .into(),
        )),
    }
    if let Some(names) = &args.fit_on_originals {
        let names: Vec<&str> = names.iter().map(|n| n.trim()).collect();
        let a = s.augment.take().ok_or_else(|| {
            CliError::Usage(
                "--fit-on-originals needs --augment or a settings file with `augment`".into(),
            )
        })?;
        s.augment = Some(
            a.fit_on_originals(&names)
                .map_err(|e| CliError::Usage(format!("--fit-on-originals: {e}")))?,
        );
    }
    if args.normalise_variance {
        s.frontend.normalise_variance = true;
    }
    if let Some(mode) = args.face_scale {
        s.face_scale = match mode {
            FaceScaleArg::Axes => crate::training::FaceScale::Axes,
            FaceScaleArg::Uniform => crate::training::FaceScale::Uniform,
        };
    }
    if args.no_refine {
        s.refine = None;
    } else if s.refine.is_none() {
        s.refine = Some(crate::training::RefineSettings::default());
    }
    Ok(s)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| CliError::at(parent, e))?;
    }
    std::fs::write(path, bytes).map_err(|e| CliError::at(path, e))
}

pub fn run(args: TrainArgs) -> Result<(), CliError> {
    let settings = settings_from(&args)?;
    let mix = load_mix(&args.corpus)?;
    let (model, summary) = train_mix(&mix.clips, &mix.origin, &mix.parts, &settings, &Bars::new())
        .map_err(|e| CliError::Message(format!("training failed: {e}")))?;
    let bytes = crate::model::to_bytes(&model, !args.exact_tables)
        .map_err(|e| CliError::Message(e.to_string()))?;
    write_file(&args.out, &bytes)?;
    eprintln!(
        "trained on {} clips: {} face frames, {} voiced, {} windows; {} sequences (training windows mean {:.0}, min {}); \
         {} HMMs, {:.1} Baum-Welch iterations on average; log-likelihood states {:.4e} -> {:.4e}, sequences {:.4e} -> {:.4e}; {:.1} s",
        summary.clips,
        summary.face_frames,
        summary.voiced_frames,
        summary.windows,
        summary.sequences,
        summary.mean_training_windows,
        summary.min_training_windows,
        summary.hmm_reports,
        summary.mean_iterations,
        summary.state_log_likelihood.0,
        summary.state_log_likelihood.1,
        summary.sequence_log_likelihood.0,
        summary.sequence_log_likelihood.1,
        summary.seconds
    );
    println!("wrote {} ({} bytes)", args.out.display(), bytes.len());
    if let Some(p) = &args.summary {
        let json =
            serde_json::to_string_pretty(&summary).map_err(|e| CliError::Message(e.to_string()))?;
        write_file(p, json.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corpus_weights_parse_after_the_last_colon() {
        let plain = weighted_corpus("corpora/vtl").expect("a plain directory");
        assert_eq!(
            (plain.dir, plain.weight),
            (PathBuf::from("corpora/vtl"), 1.0)
        );
        let half = weighted_corpus("corpora/vtl:0.5").expect("a weighted directory");
        assert_eq!((half.dir, half.weight), (PathBuf::from("corpora/vtl"), 0.5));
        let colon = weighted_corpus("runs/a:b").expect("a colon in a path");
        assert_eq!((colon.dir, colon.weight), (PathBuf::from("runs/a:b"), 1.0));
        for bad in ["corpora/vtl:0", "corpora/vtl:-1", "corpora/vtl:nan", ":0.5"] {
            assert!(weighted_corpus(bad).is_err(), "{bad}");
        }
    }
}
