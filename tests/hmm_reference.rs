//! The discrete HMM code against hmmlearn 0.3 `CategoricalHMM` reference values
//! (tools/reference/hmm/make_fixture.py): forward log-likelihood, Viterbi best-path
//! log-probability, and the parameters after exactly 1, 5 and 20 Baum-Welch iterations.
//!
//! hmmlearn has no end-state constraint, no emission floor and (with its default priors of 1)
//! no pseudo-counts, so our models run with `must_end_in_last = false`, `emission_floor = 0`,
//! `emission_prior = 0`. hmmlearn's `fit` with `tol = -inf` runs exactly `n_iter` E+M steps;
//! `train` with `tolerance = -inf` runs exactly `max_iterations` M-steps, so the counts match.
//! Both run in f64; parameters agree to about 1e-15, so the 1e-9 bound leaves room for platforms.
#![cfg(not(target_arch = "wasm32"))]

use std::path::PathBuf;

use lipsync_hmm::hmm::{log_likelihood, train, DiscreteHmm, LogHmm, TrainSettings, HMM_STATES};
use serde::Deserialize;

#[derive(Deserialize)]
struct Params {
    stay: [f64; HMM_STATES],
    emit: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Trained {
    iterations: usize,
    stay: [f64; HMM_STATES],
    emit: Vec<Vec<f64>>,
    /// Total log-likelihood before each M-step; entry 0 is the initial model's.
    history: Vec<f64>,
    /// Total log-likelihood under the parameters after the last M-step.
    final_total_log_likelihood: f64,
}

#[derive(Deserialize)]
struct Reference {
    hmmlearn_version: String,
    symbols: usize,
    initial: Params,
    sequences: Vec<Vec<u8>>,
    log_likelihood: Vec<f64>,
    viterbi_log_prob: Vec<f64>,
    trained: Vec<Trained>,
}

fn reference() -> Reference {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/hmm/hmmlearn_reference.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("bad fixture {}: {e}", path.display()))
}

fn initial_model(r: &Reference) -> DiscreteHmm {
    assert!(r.initial.emit.iter().all(|row| row.len() == r.symbols));
    DiscreteHmm {
        stay: r.initial.stay,
        emit: r.initial.emit.concat(),
        symbols: r.symbols,
        must_end_in_last: false,
    }
}

fn relative_error(ours: f64, theirs: f64) -> f64 {
    (ours - theirs).abs() / theirs.abs().max(1.0)
}

#[test]
fn forward_log_likelihood_matches_hmmlearn_score() {
    let r = reference();
    let model = initial_model(&r);
    assert_eq!(r.sequences.len(), r.log_likelihood.len());
    let mut worst = 0.0f64;
    for (i, (seq, &expected)) in r.sequences.iter().zip(&r.log_likelihood).enumerate() {
        let ours = log_likelihood(&model, seq).expect("fixture sequence is valid");
        let err = relative_error(ours, expected);
        assert!(
            err <= 1e-9,
            "sequence {i}: ours {ours} vs hmmlearn {} {expected}",
            r.hmmlearn_version
        );
        worst = worst.max(err);
    }
    println!(
        "forward: {} sequences, worst relative error {worst:.2e}",
        r.sequences.len()
    );
}

#[test]
fn viterbi_log_prob_matches_hmmlearn_decode() {
    let r = reference();
    let model = LogHmm::from_model(&initial_model(&r));
    assert_eq!(r.sequences.len(), r.viterbi_log_prob.len());
    let mut worst = 0.0f64;
    for (i, (seq, &expected)) in r.sequences.iter().zip(&r.viterbi_log_prob).enumerate() {
        let ours = f64::from(model.score(seq.iter().copied()));
        let err = relative_error(ours, expected);
        assert!(
            err <= 1e-4,
            "sequence {i}: ours {ours} vs hmmlearn {expected}"
        );
        worst = worst.max(err);
    }
    println!(
        "viterbi (f32): {} sequences, worst relative error {worst:.2e}",
        r.sequences.len()
    );
}

#[test]
fn baum_welch_matches_hmmlearn_fit_after_fixed_iteration_counts() {
    let r = reference();
    let sequences: Vec<&[u8]> = r.sequences.iter().map(|s| s.as_slice()).collect();
    let background = vec![1.0 / r.symbols as f64; r.symbols];
    assert!(!r.trained.is_empty());
    for expected in &r.trained {
        let mut model = initial_model(&r);
        let settings = TrainSettings {
            max_iterations: expected.iterations,
            tolerance: f64::NEG_INFINITY,
            emission_floor: 0.0,
            emission_prior: 0.0,
        };
        let report = train(&mut model, &sequences, &background, &settings)
            .expect("fixture sequences are valid");
        assert_eq!(report.iterations, expected.iterations);
        assert!(!report.converged);
        assert!(
            relative_error(report.initial_log_likelihood, expected.history[0]) <= 1e-9,
            "initial log-likelihood {} vs hmmlearn {}",
            report.initial_log_likelihood,
            expected.history[0]
        );
        assert!(
            relative_error(
                report.final_log_likelihood,
                expected.final_total_log_likelihood
            ) <= 1e-9,
            "after {} iterations: log-likelihood {} vs hmmlearn {}",
            expected.iterations,
            report.final_log_likelihood,
            expected.final_total_log_likelihood
        );

        let mut worst = 0.0f64;
        for s in 0..HMM_STATES {
            let d = (model.stay[s] - expected.stay[s]).abs();
            assert!(
                d <= 1e-9,
                "after {} iterations, stay[{s}]: ours {} vs hmmlearn {}",
                expected.iterations,
                model.stay[s],
                expected.stay[s]
            );
            worst = worst.max(d);
            for k in 0..r.symbols {
                let ours = model.b(s, k as u8);
                let theirs = expected.emit[s][k];
                let d = (ours - theirs).abs();
                assert!(
                    d <= 1e-9,
                    "after {} iterations, emit[{s}][{k}]: ours {ours} vs hmmlearn {theirs}",
                    expected.iterations
                );
                worst = worst.max(d);
            }
        }
        println!(
            "baum-welch {} iterations: worst parameter difference {worst:.2e}, \
             log-likelihood {:.6} -> {:.6}",
            expected.iterations, report.initial_log_likelihood, report.final_log_likelihood
        );
    }
}

#[test]
fn training_moves_parameters_so_the_comparison_is_not_trivial() {
    // Guards the fixture itself: if EM barely moved, matching it would prove little.
    let r = reference();
    let last = r.trained.last().expect("fixture has trained models");
    let moved = r
        .initial
        .emit
        .concat()
        .iter()
        .zip(last.emit.concat())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f64, f64::max);
    assert!(moved > 0.05, "EM moved emissions by only {moved}");
    assert!(last.history.windows(2).all(|w| w[1] >= w[0] - 1e-9));
}
