//! Baum-Welch re-estimation over many observation sequences, with per-step scaling.

use super::model::{check_symbols, DiscreteHmm, HmmError, HMM_STATES};
use serde::{Deserialize, Serialize};

/// Settings of one Baum-Welch run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// A settings file may give any subset of the fields; a misspelt one is an error.
#[serde(default, deny_unknown_fields)]
pub struct TrainSettings {
    /// Upper bound on EM iterations.
    pub max_iterations: usize,
    /// Stop when the mean log-likelihood per observation improves by less than this.
    pub tolerance: f64,
    /// Lowest emission probability after each re-estimation, so unseen symbols never score zero.
    pub emission_floor: f64,
    /// Dirichlet pseudo-count added to each state's emission counts, spread by the background
    /// symbol distribution; keeps sparsely trained units close to the data's overall statistics.
    pub emission_prior: f64,
}

impl Default for TrainSettings {
    fn default() -> Self {
        Self {
            max_iterations: 20,
            tolerance: 1e-4,
            emission_floor: 1e-4,
            emission_prior: 1.0,
        }
    }
}

/// What a training run did.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainReport {
    /// EM iterations run.
    pub iterations: usize,
    /// Total log-likelihood of the data before training.
    pub initial_log_likelihood: f64,
    /// Total log-likelihood of the data under the final model.
    pub final_log_likelihood: f64,
    /// Whether the tolerance was reached before the iteration limit.
    pub converged: bool,
}

/// Forward-backward sufficient statistics of one sequence, accumulated into `acc`.
struct Accumulator {
    stay_num: [f64; HMM_STATES],
    stay_den: [f64; HMM_STATES],
    emit_num: Vec<f64>,
    emit_den: [f64; HMM_STATES],
}

impl Accumulator {
    fn new(symbols: usize) -> Self {
        Self {
            stay_num: [0.0; HMM_STATES],
            stay_den: [0.0; HMM_STATES],
            emit_num: vec![0.0; HMM_STATES * symbols],
            emit_den: [0.0; HMM_STATES],
        }
    }
}

/// Scaled forward pass. Fills `alpha` (T x states) and `scale`; returns the log-likelihood, or
/// `None` when the sequence has probability zero under the model.
fn forward(model: &DiscreteHmm, obs: &[u8], alpha: &mut [f64], scale: &mut [f64]) -> Option<f64> {
    let n = HMM_STATES;
    let mut log_likelihood = 0.0;
    for (t, &o) in obs.iter().enumerate() {
        let mut sum = 0.0;
        for s in 0..n {
            let reach = if t == 0 {
                if s == 0 {
                    1.0
                } else {
                    0.0
                }
            } else {
                let prev = &alpha[(t - 1) * n..t * n];
                let stay = prev[s] * model.stay[s];
                let enter = if s > 0 {
                    prev[s - 1] * (1.0 - model.stay[s - 1])
                } else {
                    0.0
                };
                stay + enter
            };
            let a = reach * model.b(s, o);
            alpha[t * n + s] = a;
            sum += a;
        }
        if sum <= 0.0 || !sum.is_finite() {
            return None;
        }
        scale[t] = sum;
        alpha[t * n..(t + 1) * n].iter_mut().for_each(|a| *a /= sum);
        log_likelihood += sum.ln();
    }
    let last = (obs.len() - 1) * n;
    let end = if model.must_end_in_last {
        alpha[last + n - 1]
    } else {
        1.0
    };
    if end <= 0.0 {
        return None;
    }
    Some(log_likelihood + end.ln())
}

/// Log-likelihood of one sequence (forward algorithm), `-inf` when impossible.
pub fn log_likelihood(model: &DiscreteHmm, obs: &[u8]) -> Result<f64, HmmError> {
    validate(model, obs)?;
    let mut alpha = vec![0.0; obs.len() * HMM_STATES];
    let mut scale = vec![0.0; obs.len()];
    Ok(forward(model, obs, &mut alpha, &mut scale).unwrap_or(f64::NEG_INFINITY))
}

fn validate(model: &DiscreteHmm, obs: &[u8]) -> Result<(), HmmError> {
    check_symbols(obs, model.symbols)?;
    let min_len = if model.must_end_in_last {
        HMM_STATES
    } else {
        1
    };
    if obs.len() < min_len {
        return Err(HmmError::SequenceTooShort {
            len: obs.len(),
            states: HMM_STATES,
        });
    }
    Ok(())
}

/// One E-step over a sequence. Returns its log-likelihood, or `None` if it is impossible under the
/// current model (it then contributes nothing).
fn accumulate(
    model: &DiscreteHmm,
    obs: &[u8],
    acc: &mut Accumulator,
    work: &mut Work,
) -> Option<f64> {
    let n = HMM_STATES;
    let len = obs.len();
    work.resize(len);
    let ll = forward(model, obs, &mut work.alpha, &mut work.scale)?;
    let beta = &mut work.beta;
    for s in 0..n {
        beta[(len - 1) * n + s] = if !model.must_end_in_last || s == n - 1 {
            1.0
        } else {
            0.0
        };
    }
    for t in (0..len - 1).rev() {
        let o = obs[t + 1];
        for s in 0..n {
            let stay = model.stay[s] * model.b(s, o) * beta[(t + 1) * n + s];
            let next = if s + 1 < n {
                (1.0 - model.stay[s]) * model.b(s + 1, o) * beta[(t + 1) * n + s + 1]
            } else {
                0.0
            };
            beta[t * n + s] = (stay + next) / work.scale[t + 1];
        }
    }
    let alpha = &work.alpha;
    // With shared scales, P_hat = sum_s alpha_hat(T-1, s) beta_hat(T-1, s) normalises gamma and xi.
    let p_hat: f64 = (0..n)
        .map(|s| alpha[(len - 1) * n + s] * beta[(len - 1) * n + s])
        .sum();
    if p_hat <= 0.0 {
        return None;
    }
    for t in 0..len {
        for s in 0..n {
            let gamma = alpha[t * n + s] * beta[t * n + s] / p_hat;
            acc.emit_num[s * model.symbols + obs[t] as usize] += gamma;
            acc.emit_den[s] += gamma;
            if t + 1 < len {
                acc.stay_den[s] += gamma;
                let xi_stay = alpha[t * n + s]
                    * model.stay[s]
                    * model.b(s, obs[t + 1])
                    * beta[(t + 1) * n + s]
                    / (work.scale[t + 1] * p_hat);
                acc.stay_num[s] += xi_stay;
            }
        }
    }
    Some(ll)
}

#[derive(Default)]
struct Work {
    alpha: Vec<f64>,
    beta: Vec<f64>,
    scale: Vec<f64>,
}

impl Work {
    fn resize(&mut self, len: usize) {
        self.alpha.resize(len * HMM_STATES, 0.0);
        self.beta.resize(len * HMM_STATES, 0.0);
        self.scale.resize(len, 0.0);
    }
}

/// Trains `model` in place by Baum-Welch on all `sequences` and reports what happened.
///
/// `background` is the overall symbol distribution used to spread the emission prior.
pub fn train(
    model: &mut DiscreteHmm,
    sequences: &[&[u8]],
    background: &[f64],
    settings: &TrainSettings,
) -> Result<TrainReport, HmmError> {
    if sequences.is_empty() {
        return Err(HmmError::NoData);
    }
    for seq in sequences {
        validate(model, seq)?;
    }
    let total_obs: usize = sequences.iter().map(|s| s.len()).sum();
    let mut work = Work::default();
    let mut previous: Option<f64> = None;
    let mut initial = f64::NEG_INFINITY;
    let mut iterations = 0;
    let mut converged = false;
    loop {
        let mut acc = Accumulator::new(model.symbols);
        let mut total_ll = 0.0;
        for seq in sequences {
            total_ll += accumulate(model, seq, &mut acc, &mut work).unwrap_or(0.0);
        }
        if previous.is_none() {
            initial = total_ll;
        }
        if let Some(prev) = previous {
            if (total_ll - prev) / total_obs as f64 <= settings.tolerance {
                converged = true;
                // The last M-step did not help enough; the current model is the answer.
                return Ok(TrainReport {
                    iterations,
                    initial_log_likelihood: initial,
                    final_log_likelihood: total_ll,
                    converged,
                });
            }
        }
        if iterations >= settings.max_iterations {
            return Ok(TrainReport {
                iterations,
                initial_log_likelihood: initial,
                final_log_likelihood: total_ll,
                converged,
            });
        }
        maximise(model, &acc, background, settings);
        previous = Some(total_ll);
        iterations += 1;
    }
}

fn maximise(
    model: &mut DiscreteHmm,
    acc: &Accumulator,
    background: &[f64],
    settings: &TrainSettings,
) {
    let k = model.symbols;
    for s in 0..HMM_STATES - 1 {
        if acc.stay_den[s] > 0.0 {
            model.stay[s] = acc.stay_num[s] / acc.stay_den[s];
        }
    }
    model.stay[HMM_STATES - 1] = 1.0;
    for s in 0..HMM_STATES {
        let den = acc.emit_den[s] + settings.emission_prior;
        if den <= 0.0 {
            continue;
        }
        for sym in 0..k {
            let bg = background.get(sym).copied().unwrap_or(1.0 / k as f64);
            model.emit[s * k + sym] =
                (acc.emit_num[s * k + sym] + settings.emission_prior * bg) / den;
        }
    }
    model.normalise_emissions(settings.emission_floor);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force_likelihood(model: &DiscreteHmm, obs: &[u8]) -> f64 {
        // Sum over every state path (4^T), for small T.
        let t_len = obs.len();
        let mut total = 0.0;
        let paths = HMM_STATES.pow(t_len as u32);
        for code in 0..paths {
            let mut path = vec![0usize; t_len];
            let mut c = code;
            for p in path.iter_mut() {
                *p = c % HMM_STATES;
                c /= HMM_STATES;
            }
            if path[0] != 0 {
                continue;
            }
            if model.must_end_in_last && path[t_len - 1] != HMM_STATES - 1 {
                continue;
            }
            let mut p = model.b(0, obs[0]);
            for t in 1..t_len {
                let (a, b) = (path[t - 1], path[t]);
                let trans = if b == a {
                    model.stay[a]
                } else if b == a + 1 {
                    1.0 - model.stay[a]
                } else {
                    0.0
                };
                p *= trans * model.b(b, obs[t]);
            }
            total += p;
        }
        total.ln()
    }

    fn example_model(must_end: bool) -> DiscreteHmm {
        DiscreteHmm {
            stay: [0.6, 0.3, 0.5, 1.0],
            emit: vec![
                0.7, 0.2, 0.1, //
                0.1, 0.8, 0.1, //
                0.3, 0.3, 0.4, //
                0.05, 0.05, 0.9,
            ],
            symbols: 3,
            must_end_in_last: must_end,
        }
    }

    #[test]
    fn forward_matches_sum_over_all_paths() {
        for must_end in [false, true] {
            let model = example_model(must_end);
            for obs in [&[0u8, 1, 2, 2][..], &[0, 0, 1, 1, 2, 2], &[2, 1, 0, 2, 1]] {
                let fast = log_likelihood(&model, obs).expect("test case");
                let slow = brute_force_likelihood(&model, obs);
                assert!((fast - slow).abs() < 1e-10, "{fast} vs {slow}");
            }
        }
    }

    #[test]
    fn hand_computed_single_path_case() {
        // With an end constraint and T = 4 only the path 0-1-2-3 exists:
        // P = b0(0) * (1-0.6) * b1(1) * (1-0.3) * b2(2) * (1-0.5) * b3(2)
        let model = example_model(true);
        let expected = 0.7 * 0.4 * 0.8 * 0.7 * 0.4 * 0.5 * 0.9;
        let ll = log_likelihood(&model, &[0, 1, 2, 2]).expect("test case");
        assert!((ll - f64::ln(expected)).abs() < 1e-12);
    }

    #[test]
    fn training_never_lowers_likelihood_and_learns_the_pattern() {
        let seqs: Vec<Vec<u8>> = (0..30)
            .map(|i| {
                let mut v = vec![0u8; 2 + i % 3];
                v.extend(vec![1u8; 2 + (i / 3) % 2]);
                v.extend(vec![2u8; 2]);
                v.extend(vec![0u8; 1 + i % 2]);
                v
            })
            .collect();
        let refs: Vec<&[u8]> = seqs.iter().map(|s| s.as_slice()).collect();
        let mut model =
            DiscreteHmm::from_uniform_segmentation(&refs, 3, &[1.0 / 3.0; 3], 0.1, true)
                .expect("test case");
        let settings = TrainSettings {
            max_iterations: 50,
            tolerance: 0.0,
            emission_floor: 1e-6,
            emission_prior: 0.0,
        };
        let report = train(&mut model, &refs, &[1.0 / 3.0; 3], &settings).expect("test case");
        assert!(report.final_log_likelihood >= report.initial_log_likelihood);
        assert!(
            model.b(1, 1) > 0.8,
            "state 1 should emit symbol 1: {:?}",
            model.emit
        );
        assert!(
            model.b(2, 2) > 0.8,
            "state 2 should emit symbol 2: {:?}",
            model.emit
        );
        assert!(
            model.b(3, 0) > 0.8,
            "state 3 should emit symbol 0: {:?}",
            model.emit
        );
    }

    #[test]
    fn floor_keeps_unseen_symbols_possible() {
        let seqs = [vec![0u8, 0, 0, 0, 0]];
        let refs: Vec<&[u8]> = seqs.iter().map(|s| s.as_slice()).collect();
        let mut model = DiscreteHmm::uniform(4, 0.5, false);
        let settings = TrainSettings {
            emission_prior: 0.0,
            emission_floor: 1e-3,
            ..TrainSettings::default()
        };
        train(&mut model, &refs, &[0.25; 4], &settings).expect("test case");
        let ll = log_likelihood(&model, &[3, 3, 3, 3]).expect("test case");
        assert!(ll.is_finite());
    }

    #[test]
    fn bad_symbols_and_short_sequences_are_errors() {
        let mut model = DiscreteHmm::uniform(3, 0.5, true);
        let bad = [vec![0u8, 1, 5, 1]];
        let refs: Vec<&[u8]> = bad.iter().map(|s| s.as_slice()).collect();
        let err = train(&mut model, &refs, &[], &TrainSettings::default()).unwrap_err();
        assert!(matches!(
            err,
            HmmError::SymbolOutOfRange {
                symbol: 5,
                position: 2,
                ..
            }
        ));
        let short = [vec![0u8, 1]];
        let refs: Vec<&[u8]> = short.iter().map(|s| s.as_slice()).collect();
        assert!(matches!(
            train(&mut model, &refs, &[], &TrainSettings::default()),
            Err(HmmError::SequenceTooShort { .. })
        ));
        assert_eq!(
            train(&mut model, &[], &[], &TrainSettings::default()),
            Err(HmmError::NoData)
        );
    }
}
