//! `lipsync eval`.

use super::train_cmd::load_split;
use super::{options, read_model, CliError};
use crate::corpus::{Clip, Split};
use crate::eval::{evaluate, Condition, EvalMode, EvalReport, EvalSettings};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `lipsync eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Corpus whose test split is scored; repeatable.
    #[arg(long, required = true)]
    corpus: Vec<PathBuf>,
    /// Model file.
    #[arg(long)]
    model: PathBuf,
    /// Corpora whose training split fits the baselines (default: the --corpus ones).
    #[arg(long)]
    train_corpus: Vec<PathBuf>,
    /// Only clips of this language (`en`), or not of it (`!en`).
    #[arg(long)]
    language: Option<String>,
    /// Real time with adaptive means instead of calibration on another clip of the speaker.
    #[arg(long)]
    adaptive: bool,
    /// Real time with the live path's low-latency options (faces decoded without waiting for
    /// the delta lookahead, onsets at any sequence position) instead of the paper's decoder.
    #[arg(long)]
    low_latency: bool,
    /// Real time: silent faces after voice still decoded as voice (0 = paper).
    #[arg(long, default_value_t = crate::decoding::DEFAULT_HANGOVER_FACES)]
    hangover: usize,
    /// Do not correct the faces with the model's refiners.
    #[arg(long)]
    no_refine: bool,
    /// Skip the baselines.
    #[arg(long)]
    no_baselines: bool,
    /// Soft output temperature (0 = the paper's hard decision).
    #[arg(long, default_value_t = crate::decoding::DEFAULT_SOFT_TEMPERATURE, value_parser = options::non_negative)]
    soft: f32,
    /// Smoothing weights (offline and real time) as
    /// `silence_voice,state_state,state_sequence,different_sequences`, each at least 0.
    #[arg(long, value_name = "W,W,W,W", value_parser = options::smoothing_weights)]
    smoothing: Option<crate::smoothing::SmoothingSettings>,
    /// A face frame is voiced when at least this many of its 4 acoustic frames are.
    #[arg(long, default_value_t = crate::decoding::DEFAULT_VOICED_MIN, value_parser = options::voiced_min)]
    voiced_min: usize,
    /// Offline: silent gaps of at most this many faces inside speech decode as voice (0 = paper).
    #[arg(long, default_value_t = crate::decoding::DEFAULT_BRIDGE_FACES)]
    bridge: usize,
    /// Offline: move the voicing threshold by this many dB (negative = more voice).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = options::finite)]
    threshold_offset: f32,
    /// Score the training split's clips instead of the held-out ones, for tuning decoder
    /// settings without looking at the held-out split (the model has seen these clips, so
    /// figures run high; compare settings, not models). Baselines are skipped.
    #[arg(long)]
    tune_on_train: bool,
    /// Real time: voiced frames after which a stream's own means weigh as much as the model's
    /// stream priors (overrides the model's value; for tuning).
    #[arg(long, value_name = "FRAMES")]
    prior_weight: Option<f32>,
    /// Score the real-time rows only (warm and cold; no offline modes, no baselines).
    #[arg(long)]
    realtime_only: bool,
    /// Vocal-tract-length normalisation: search the front end's frequency warp over each clip
    /// by the model's likelihood (`likelihood`) or the codebooks' distortion (`distortion`),
    /// or use a fixed warp factor (e.g. `1.1`); `off` is the paper (no warp). The offline
    /// modes and the warm real-time row use the searched warp.
    #[arg(long, default_value = options::DEFAULT_VTLN, value_parser = options::vtln)]
    vtln: options::Vtln,
    /// With `--vtln likelihood|distortion`: how much better than no warp a warp must fit per
    /// step of the warp grid away from 1 (nats per voiced frame, or a fraction of the unwarped
    /// distortion).
    #[arg(long, default_value_t = crate::decoding::warp_search::DEFAULT_WARP_PRIOR as f32, value_parser = options::non_negative)]
    vtln_prior: f32,
    /// Write, for the clean clips and each `--conditions` condition, every clip's fit under
    /// every warp of the search grid (both criteria) and the exact offline lip-height r it gives,
    /// as JSON: the table the VTLN's criterion and prior are chosen on (a validation split).
    #[arg(long, value_name = "FILE")]
    vtln_table: Option<PathBuf>,
    /// The cold real-time row runs the live warp estimate (as a stream would, from no warp)
    /// instead of no warp.
    #[arg(long)]
    vtln_live: bool,
    /// Also score the held-out clips transformed: a comma-separated list of conditions
    /// (`clean`, `warp:F`, `pitch:CENTS`, `telephone`, `room:RT60:DRR`, `white:SNR`,
    /// `babble:SNR`, `gain:DB`) or `standard` (docs/training.md); prints a table of exact
    /// offline and real-time r per condition.
    #[arg(long, value_delimiter = ',')]
    conditions: Vec<String>,
    /// Seed of the conditions' noise, rooms and babble talkers.
    #[arg(long, default_value_t = 1, requires = "conditions")]
    condition_seed: u64,
    /// Write the conditions table as JSON here.
    #[arg(long, requires = "conditions")]
    conditions_out: Option<PathBuf>,
    /// Also score the model on another corpus's held-out clips (all languages), per speaker of
    /// its main language and per other language: the cross-speaker check (repeatable).
    #[arg(long, value_name = "DIR")]
    cross_corpus: Vec<PathBuf>,
    /// Write the cross-corpus tables as JSON here.
    #[arg(long, requires = "cross_corpus")]
    cross_corpus_out: Option<PathBuf>,
    /// Print every clip's scores.
    #[arg(long)]
    per_clip: bool,
    /// Write the full report as JSON.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// How often each warp was chosen, and what the search cost against one exact decode.
fn warp_summary(report: &EvalReport) -> String {
    let mut counts: Vec<(f32, usize)> = Vec::new();
    for &w in &report.warps {
        match counts.iter_mut().find(|c| c.0 == w) {
            Some(c) => c.1 += 1,
            None => counts.push((w, 1)),
        }
    }
    counts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let listed: Vec<String> = counts.iter().map(|(w, n)| format!("{w:.3} x{n}")).collect();
    format!(
        "vtln: warps chosen {}; search {:.1} s = {:.2}x the exact decode ({:.1} s)",
        listed.join(", "),
        report.warp_search_seconds,
        report.warp_search_seconds / report.exact_decode_seconds.max(1e-9),
        report.exact_decode_seconds
    )
}

/// `--vtln-table`: the clean clips, then each condition.
fn write_warp_table(
    model: &crate::model::Model,
    test: &[Clip],
    conditions: &[Condition],
    args: &EvalArgs,
    settings: &EvalSettings,
    path: &std::path::Path,
) -> Result<(), CliError> {
    #[derive(serde::Serialize)]
    struct Table {
        condition: String,
        rows: Vec<crate::eval::warp_table::WarpRow>,
    }
    let search = crate::decoding::WarpSearch::recommended();
    let mut tables = Vec::new();
    let mut names = vec![Condition::Clean];
    names.extend(
        conditions
            .iter()
            .filter(|c| **c != Condition::Clean)
            .cloned(),
    );
    for condition in names {
        let clips = if condition == Condition::Clean {
            test.to_vec()
        } else {
            condition.apply(test, args.condition_seed)
        };
        let rows = crate::eval::warp_table::warp_table(model, &clips, settings, &search)
            .map_err(|e| CliError::Message(format!("--vtln-table, condition {condition}: {e}")))?;
        eprintln!("vtln table: {condition} done");
        tables.push(Table {
            condition: condition.to_string(),
            rows,
        });
    }
    let json = serde_json::to_string(&tables).map_err(|e| CliError::Message(e.to_string()))?;
    std::fs::write(path, json).map_err(|e| CliError::at(path, e))
}

fn keep_language(clips: Vec<Clip>, filter: &Option<String>) -> Vec<Clip> {
    match filter.as_deref() {
        None => clips,
        Some(f) => match f.strip_prefix('!') {
            Some(not) => clips
                .into_iter()
                .filter(|c| c.info.language != not)
                .collect(),
            None => clips.into_iter().filter(|c| c.info.language == f).collect(),
        },
    }
}

fn parse_conditions(names: &[String]) -> Result<Vec<Condition>, CliError> {
    let mut out = Vec::new();
    for name in names {
        if name.trim() == "standard" {
            out.extend(crate::eval::conditions::STANDARD);
        } else {
            out.push(
                Condition::parse(name)
                    .map_err(|e| CliError::Usage(format!("--conditions: {e}")))?,
            );
        }
    }
    Ok(out)
}

/// Scores of one condition.
#[derive(serde::Serialize)]
struct ConditionRow {
    condition: String,
    exact_offline_lip_height_r: f64,
    realtime_lip_height_r: f64,
    exact_offline_lip_width_r: f64,
}

fn lip_r(report: &EvalReport, mode: EvalMode) -> (f64, f64) {
    report
        .summary
        .iter()
        .find(|s| s.mode == mode.name())
        .map_or((f64::NAN, f64::NAN), |s| (s.lip_height_r, s.lip_width_r))
}

fn score_conditions(
    model: &crate::model::Model,
    test: &[Clip],
    conditions: &[Condition],
    seed: u64,
    clean: &EvalReport,
    settings: &EvalSettings,
) -> Result<Vec<ConditionRow>, CliError> {
    let quick = EvalSettings {
        skip_baselines: true,
        paper_offline: false,
        ..settings.clone()
    };
    let mut rows = Vec::new();
    for (k, condition) in conditions.iter().enumerate() {
        let started = std::time::Instant::now();
        let report = if *condition == Condition::Clean {
            clean.clone()
        } else {
            let transformed = condition.apply(test, seed);
            evaluate(model, &[], &transformed, &quick)
                .map_err(|e| CliError::Message(format!("condition {condition}: {e}")))?
        };
        let (exact, width) = lip_r(&report, EvalMode::ExactOffline);
        let (realtime, _) = lip_r(&report, EvalMode::Realtime);
        if !report.warps.is_empty() {
            eprintln!("condition {condition}: {}", warp_summary(&report));
        }
        eprintln!(
            "condition {}/{} {condition}: exact {exact:.3}, real time {realtime:.3} ({:.1} s)",
            k + 1,
            conditions.len(),
            started.elapsed().as_secs_f64()
        );
        rows.push(ConditionRow {
            condition: condition.to_string(),
            exact_offline_lip_height_r: exact,
            realtime_lip_height_r: realtime,
            exact_offline_lip_width_r: width,
        });
    }
    Ok(rows)
}

pub fn run(args: EvalArgs) -> Result<(), CliError> {
    let conditions = parse_conditions(&args.conditions)?;
    if conditions.is_empty() && args.conditions_out.is_some() {
        return Err(CliError::Usage(
            "--conditions-out needs --conditions".into(),
        ));
    }
    let mut model = read_model(&args.model)?;
    if let Some(weight) = args.prior_weight {
        let Some(priors) = model.priors.as_mut() else {
            return Err(CliError::Message(format!(
                "--prior-weight: {} has no stream priors (model format 2 or older; retrain it)",
                args.model.display()
            )));
        };
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(CliError::Message(format!(
                "--prior-weight must be a number >= 0, got {weight}"
            )));
        }
        priors.weight_frames = weight;
    }
    let scored = if args.tune_on_train {
        Split::Train
    } else {
        Split::Test
    };
    let (test, _) = load_split(&args.corpus, scored)?;
    let test = keep_language(test, &args.language);
    let train = if args.no_baselines || args.tune_on_train || args.realtime_only {
        Vec::new()
    } else {
        let dirs = if args.train_corpus.is_empty() {
            &args.corpus
        } else {
            &args.train_corpus
        };
        load_split(dirs, Split::Train)?.0
    };
    let settings = EvalSettings {
        realtime_normalisation: args.adaptive.then(crate::decoding::realtime::adaptive),
        skip_baselines: args.no_baselines || args.tune_on_train,
        realtime_low_latency: args.low_latency,
        realtime_hangover_faces: args.hangover,
        soft_temperature: super::synth_cmd::soft(args.soft),
        voiced_min: args.voiced_min,
        bridge_faces: args.bridge,
        threshold_offset_db: args.threshold_offset,
        refine: !args.no_refine,
        realtime_only: args.realtime_only,
        vtln: args.vtln.search(f64::from(args.vtln_prior)),
        vtln_live: args.vtln_live,
        ..EvalSettings::default()
    };
    let mut settings = settings;
    if let Some(s) = &args.smoothing {
        settings.smoothing = s.clone();
        settings.realtime_smoothing = s.clone();
    }
    let started = std::time::Instant::now();
    let report =
        evaluate(&model, &train, &test, &settings).map_err(|e| CliError::Message(e.to_string()))?;
    if args.per_clip {
        for (mode, scores) in &report.clips {
            for s in scores {
                println!(
                    "{mode:>16} {:>14} r_h {:+.3} r_w {:+.3} rmse {:.4}",
                    s.clip, s.lip_height_r, s.lip_width_r, s.rmse
                );
            }
        }
    }
    println!(
        "{} test clips, {:.1} s",
        test.len(),
        started.elapsed().as_secs_f64()
    );
    println!("| mode | lip-height r | lip-width r | landmark RMSE | silence / sequence / state |");
    println!("|---|---|---|---|---|");
    for s in &report.summary {
        println!(
            "| {} | {:.3} | {:.3} | {:.4} | {:.2} / {:.2} / {:.2} |",
            s.mode, s.lip_height_r, s.lip_width_r, s.rmse, s.sources[0], s.sources[1], s.sources[2]
        );
    }
    if !report.warps.is_empty() {
        println!("{}", warp_summary(&report));
    }
    let cold = &report.cold_start;
    println!(
        "cold start: first voiced face {:.1} ms after the first voiced frame (median; p90 {:.1}, max {:.1}); {} clips never voiced",
        cold.median_ms, cold.p90_ms, cold.max_ms, cold.never_voiced
    );
    for s in report.summary.iter().filter(|s| s.undefined_r != [0, 0]) {
        println!(
            "{}: r undefined (a flat track) on {} clips for lip height and {} for lip width, left out of its means",
            s.mode, s.undefined_r[0], s.undefined_r[1]
        );
    }
    if let Some(p) = &args.out {
        let json =
            serde_json::to_string_pretty(&report).map_err(|e| CliError::Message(e.to_string()))?;
        std::fs::write(p, json).map_err(|e| CliError::at(p, e))?;
    }
    if !conditions.is_empty() {
        print_conditions(&model, &test, &conditions, &args, &report, &settings)?;
    }
    if !args.cross_corpus.is_empty() {
        cross_corpus(&model, &args, &settings)?;
    }
    if let Some(path) = &args.vtln_table {
        write_warp_table(&model, &test, &conditions, &args, &settings, path)?;
    }
    Ok(())
}

/// The table of `--conditions`.
fn print_conditions(
    model: &crate::model::Model,
    test: &[Clip],
    conditions: &[Condition],
    args: &EvalArgs,
    report: &EvalReport,
    settings: &EvalSettings,
) -> Result<(), CliError> {
    let rows = score_conditions(
        model,
        test,
        conditions,
        args.condition_seed,
        report,
        settings,
    )?;
    println!();
    println!("| condition (seed {}) | exact-offline lip-height r | real-time lip-height r | exact-offline lip-width r |", args.condition_seed);
    println!("|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {:.3} | {:.3} | {:.3} |",
            r.condition,
            r.exact_offline_lip_height_r,
            r.realtime_lip_height_r,
            r.exact_offline_lip_width_r
        );
    }
    if let Some(p) = &args.conditions_out {
        let json =
            serde_json::to_string_pretty(&rows).map_err(|e| CliError::Message(e.to_string()))?;
        std::fs::write(p, json).map_err(|e| CliError::at(p, e))?;
    }
    Ok(())
}

/// Cross-corpus rows of one corpus, for `--cross-corpus-out`.
#[derive(serde::Serialize)]
struct CrossCorpusTable {
    corpus: String,
    groups: Vec<crate::eval::cross_corpus::GroupScore>,
}

/// `--cross-corpus`: every held-out clip of each corpus, exact offline and real time, grouped
/// by speaker and language.
fn cross_corpus(
    model: &crate::model::Model,
    args: &EvalArgs,
    settings: &EvalSettings,
) -> Result<(), CliError> {
    let quick = EvalSettings {
        skip_baselines: true,
        paper_offline: false,
        ..settings.clone()
    };
    let mut tables = Vec::new();
    for dir in &args.cross_corpus {
        let started = std::time::Instant::now();
        let (clips, _) = load_split(std::slice::from_ref(dir), Split::Test)?;
        let report = evaluate(model, &[], &clips, &quick)
            .map_err(|e| CliError::Message(format!("{}: {e}", dir.display())))?;
        let infos: Vec<crate::corpus::ClipInfo> = clips.iter().map(|c| c.info.clone()).collect();
        let groups = crate::eval::cross_corpus::group_scores(&report, &infos);
        println!();
        println!(
            "| {} held-out ({} clips, {:.1} s) | clips | exact-offline lip-height r | real-time lip-height r | exact-offline lip-width r |",
            dir.display(),
            clips.len(),
            started.elapsed().as_secs_f64()
        );
        println!("|---|---|---|---|---|");
        for g in &groups {
            println!(
                "| {} | {} | {:.3} | {:.3} | {:.3} |",
                g.group,
                g.clips,
                g.exact_lip_height_r,
                g.realtime_lip_height_r,
                g.exact_lip_width_r
            );
        }
        tables.push(CrossCorpusTable {
            corpus: dir.display().to_string(),
            groups,
        });
    }
    if let Some(p) = &args.cross_corpus_out {
        let json =
            serde_json::to_string_pretty(&tables).map_err(|e| CliError::Message(e.to_string()))?;
        std::fs::write(p, json).map_err(|e| CliError::at(p, e))?;
    }
    Ok(())
}
