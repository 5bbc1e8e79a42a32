//! `lipsync synth`.

use super::{options, read_model, CliError};
use crate::audio::decode::decode_file;
use crate::decoding::{
    run_realtime, search_warp, synthesize_analysis, synthesize_warped, DecodeSettings, FaceFrame,
    RealtimeOptions, SearchKind, SynthError, WarpMode,
};
use crate::features::Normalisation;
use crate::output::{
    avatar_rig, mouth_cues, to_avatar_csv, to_avatar_json, to_csv, to_json, to_rhubarb_json,
    to_rhubarb_tsv, AvatarKind, ShapeStats,
};
use crate::smoothing::SmoothingSettings;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Search {
    Paper,
    Exact,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Format {
    Csv,
    Json,
    /// Rhubarb Lip Sync JSON mouth cues.
    Rhubarb,
    /// Rhubarb Lip Sync TSV mouth cues.
    RhubarbTsv,
    /// The 15 Oculus/Meta viseme weights per face (JSON for a .json --out, else CSV).
    Visemes,
    /// ARKit mouth and jaw blend shapes per face (JSON for a .json --out, else CSV).
    Blendshapes,
    /// VRM 1.0 mouth expressions per face (JSON for a .json --out, else CSV).
    Vrm,
}

/// Arguments of `lipsync synth`.
#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Input audio (WAV, MP3, OGG Vorbis, FLAC).
    input: PathBuf,
    /// Model file (.lsm).
    #[arg(long)]
    model: PathBuf,
    /// Use the real-time decoder (R = 1, one level) instead of offline synthesis.
    #[arg(long)]
    realtime: bool,
    /// Offline search: the paper's bounded level building or the exact search.
    #[arg(long, value_enum, default_value = "exact", conflicts_with = "realtime")]
    search: Search,
    /// Real time: calibrate the means and the silence threshold on the first SECONDS of input,
    /// the face moving meanwhile (from the model's stream priors); default adaptive means.
    #[arg(long, value_name = "SECONDS", requires = "realtime", value_parser = options::calibration_seconds)]
    calibrate: Option<f32>,
    /// Real time: the paper's calibration, which waits: the first SECONDS of input calibrate
    /// and the mouth stays closed until they are over.
    #[arg(
        long,
        value_name = "SECONDS",
        requires = "realtime",
        conflicts_with = "calibrate",
        value_parser = options::calibration_seconds
    )]
    calibrate_wait: Option<f32>,
    /// Real time with the live worklet's low-latency options (faces decoded without waiting for
    /// the delta lookahead) instead of the paper's decoder.
    #[arg(long, requires = "realtime")]
    low_latency: bool,
    /// Output the posterior-weighted mean of each line's candidates at this temperature (nats per
    /// acoustic frame) instead of the winner's shape; 0 gives the paper's hard decision.
    #[arg(long, default_value_t = crate::decoding::DEFAULT_SOFT_TEMPERATURE, value_parser = options::non_negative)]
    soft: f32,
    /// A face frame is voiced when at least this many of its 4 acoustic frames are above the
    /// silence threshold (the paper: 2).
    #[arg(long, default_value_t = crate::decoding::DEFAULT_VOICED_MIN, value_parser = options::voiced_min)]
    voiced_min: usize,
    /// Offline: silent gaps inside speech of at most this many 40 ms faces are decoded as
    /// voice (the paper: 0).
    #[arg(long, default_value_t = crate::decoding::DEFAULT_BRIDGE_FACES, conflicts_with = "realtime")]
    bridge: usize,
    /// Real time: silent faces after voice still decoded as voice (the paper: 0).
    #[arg(long, default_value_t = crate::decoding::DEFAULT_HANGOVER_FACES, requires = "realtime")]
    hangover: usize,
    /// Turn smoothing off.
    #[arg(long)]
    no_smooth: bool,
    /// Do not correct the faces with the model's refiner (the paper has none).
    #[arg(long)]
    no_refine: bool,
    /// Vocal-tract-length normalisation: search the front end's frequency warp over the file by
    /// the codebooks' distortion (`distortion`) or the model's likelihood (`likelihood`), then
    /// decode with it (also with --realtime: file mode), or use a fixed warp factor (e.g.
    /// `1.1`); `off` is the paper (no warp).
    #[arg(long, default_value = options::DEFAULT_VTLN, value_parser = options::vtln)]
    vtln: options::Vtln,
    /// With `--vtln likelihood|distortion`: how much better than no warp a warp must fit per
    /// step of the warp grid away from 1 (nats per voiced frame, or a fraction of the unwarped
    /// distortion).
    #[arg(long, default_value_t = crate::decoding::warp_search::DEFAULT_WARP_PRIOR as f32, value_parser = options::non_negative)]
    vtln_prior: f32,
    /// Output file; the format follows the extension unless --format is given.
    #[arg(long)]
    out: PathBuf,
    /// Output format.
    #[arg(long, value_enum)]
    format: Option<Format>,
}

/// `Some(t)` for a positive temperature, `None` (the paper's hard decision) otherwise.
pub(crate) fn soft(t: f32) -> Option<f32> {
    (t > 0.0).then_some(t)
}

/// Offline or real-time synthesis of a whole file, as the CLI and the tests run it.
pub(crate) fn synthesize_file(args: &SynthArgs) -> Result<Vec<FaceFrame>, CliError> {
    let model = read_model(&args.model)?;
    let audio = decode_file(&args.input).map_err(|e| CliError::at(&args.input, e))?;
    let smoothing = if args.no_smooth {
        SmoothingSettings::off()
    } else {
        SmoothingSettings::default()
    };
    // The search's analysis under the chosen warp is what the offline decode reads.
    let searched = match args.vtln.search(f64::from(args.vtln_prior)) {
        None => None,
        Some(search) => {
            let decode = DecodeSettings {
                voiced_min: args.voiced_min,
                bridge_faces: args.bridge,
                ..DecodeSettings::default()
            };
            Some(
                search_warp(&model, &audio.samples, audio.sample_rate, &search, &decode)
                    .map_err(|e| CliError::at(&args.input, e))?,
            )
        }
    };
    let warp = searched.as_ref().map_or(1.0, |(choice, _)| choice.warp);
    if args.realtime {
        let norm = match (args.calibrate, args.calibrate_wait) {
            (Some(seconds), _) => Normalisation::Calibrate { seconds },
            (None, Some(seconds)) => Normalisation::WaitingCalibration { seconds },
            (None, None) => crate::decoding::realtime::adaptive(),
        };
        run_realtime(&model, &audio.samples, audio.sample_rate, norm, {
            let options = RealtimeOptions {
                smoothing,
                voiced_min: args.voiced_min,
                hangover_faces: args.hangover,
                soft_temperature: soft(args.soft),
                refine: !args.no_refine,
                warp,
                ..RealtimeOptions::default()
            };
            if args.low_latency {
                options.low_latency()
            } else {
                options
            }
        })
        .map_err(|e| CliError::at(&args.input, e))
    } else {
        let decode = DecodeSettings {
            search: if args.search == Search::Paper {
                SearchKind::Paper
            } else {
                SearchKind::Exact
            },
            voiced_min: args.voiced_min,
            bridge_faces: args.bridge,
            soft_temperature: soft(args.soft),
            refine: !args.no_refine,
            ..DecodeSettings::default()
        };
        let track = match &searched {
            Some((_, analysis)) => {
                synthesize_analysis(&model, analysis, &decode, &smoothing, &mut |_| {}).ok_or(
                    SynthError::TooShort {
                        samples: audio.samples.len(),
                        sample_rate: audio.sample_rate,
                    },
                )
            }
            None => synthesize_warped(
                &model,
                &audio.samples,
                audio.sample_rate,
                WarpMode::Fixed(1.0),
                &decode,
                &smoothing,
            )
            .map(|(track, _)| track),
        }
        .map_err(|e| CliError::at(&args.input, e))?;
        Ok(track.frames)
    }
}

fn out_is_json(args: &SynthArgs) -> bool {
    args.out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
}

/// The avatar track of `frames` in the weights `kind`, JSON or CSV by the --out extension.
fn avatar_text(
    args: &SynthArgs,
    frames: &[FaceFrame],
    kind: AvatarKind,
) -> Result<String, CliError> {
    let rig = avatar_rig(&read_model(&args.model)?);
    Ok(if out_is_json(args) {
        to_avatar_json(frames, &rig, kind)
    } else {
        to_avatar_csv(frames, &rig, kind)
    })
}

pub fn run(args: SynthArgs) -> Result<(), CliError> {
    let format = args.format.unwrap_or_else(|| {
        match args
            .out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("json") => Format::Json,
            Some("tsv") => Format::RhubarbTsv,
            _ => Format::Csv,
        }
    });
    let frames = synthesize_file(&args)?;
    let text = match format {
        Format::Csv => to_csv(&frames),
        Format::Json => to_json(&frames),
        Format::Rhubarb | Format::RhubarbTsv => {
            let model = read_model(&args.model)?;
            let cues = mouth_cues(&frames, &ShapeStats::of_model(&model));
            if format == Format::Rhubarb {
                to_rhubarb_json(&cues, &args.input.display().to_string())
            } else {
                to_rhubarb_tsv(&cues)
            }
        }
        Format::Visemes => avatar_text(&args, &frames, AvatarKind::Visemes)?,
        Format::Blendshapes => avatar_text(&args, &frames, AvatarKind::Blendshapes)?,
        Format::Vrm => avatar_text(&args, &frames, AvatarKind::Vrm)?,
    };
    std::fs::write(&args.out, text).map_err(|e| CliError::at(&args.out, e))?;
    let voiced = frames
        .iter()
        .filter(|f| f.source.kind() != "silence")
        .count();
    println!(
        "wrote {} frames ({} voiced) to {}",
        frames.len(),
        voiced,
        args.out.display()
    );
    Ok(())
}
