"""Reference values for src/hmm from hmmlearn's CategoricalHMM.

Builds a 4-state left-right discrete HMM that starts in state 0, fixed initial parameters and
fixed observation sequences (numpy seed 20240611), and records what hmmlearn computes:
per-sequence forward log-likelihood (`score`), Viterbi best-path log-probability (`decode`), and
the parameters after exactly 1, 5 and 20 Baum-Welch iterations over all sequences together.

hmmlearn's `fit` runs, per iteration, one E-step on the current parameters (its log-likelihood is
appended to `monitor_.history`) and then one M-step; it stops after `n_iter` iterations or when
the last two history entries differ by less than `tol`. With `tol=-inf` it always runs exactly
`n_iter` M-steps, which is what `hmm::train` does with `tolerance = -inf` and
`max_iterations = n_iter`. `history[0]` is the likelihood of the initial model.

Each quantity is computed with both of hmmlearn's implementations ('log' and 'scaling'); they
must agree before the fixture is written.
"""

import json
import math
import sys

import hmmlearn
import numpy as np
from hmmlearn.hmm import CategoricalHMM

STATES = 4
SYMBOLS = 6
SEQUENCES = 36
MIN_LEN, MAX_LEN = 4, 20
ITERATIONS = (1, 5, 20)
SEED = 20240611


def left_right_transmat(stay):
    t = np.zeros((STATES, STATES))
    for s in range(STATES):
        t[s, s] = stay[s]
        if s + 1 < STATES:
            t[s, s + 1] = 1.0 - stay[s]
    return t


def sample(rng, stay, emit, length):
    state, out = 0, []
    for _ in range(length):
        out.append(int(rng.choice(SYMBOLS, p=emit[state])))
        if state + 1 < STATES and rng.random() >= stay[state]:
            state += 1
    return out


def model(stay, emit, implementation, n_iter=1):
    m = CategoricalHMM(
        n_components=STATES,
        n_features=SYMBOLS,
        params="te",
        init_params="",
        n_iter=n_iter,
        tol=-math.inf,
        implementation=implementation,
    )
    m.startprob_ = np.eye(STATES)[0]
    m.transmat_ = left_right_transmat(stay)
    m.emissionprob_ = np.array(emit, dtype=float)
    return m


def check_close(name, a, b, rel=1e-10):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.maximum(np.abs(a), np.abs(b)).max() or 1.0
    diff = np.abs(a - b).max()
    if diff > rel * max(scale, 1.0):
        sys.exit(f"hmmlearn implementations disagree on {name}: max diff {diff}")


def main(out_path):
    rng = np.random.default_rng(SEED)
    # The data come from one model, training starts from another, so EM has work to do.
    true_stay = [0.7, 0.5, 0.8, 1.0]
    true_emit = rng.dirichlet(np.full(SYMBOLS, 0.7), size=STATES)
    sequences = [
        sample(rng, true_stay, true_emit, int(rng.integers(MIN_LEN, MAX_LEN + 1)))
        for _ in range(SEQUENCES)
    ]
    init_stay = [0.6, 0.6, 0.6, 1.0]
    init_emit = rng.dirichlet(np.full(SYMBOLS, 3.0), size=STATES)

    X = np.concatenate([np.array(s).reshape(-1, 1) for s in sequences])
    lengths = [len(s) for s in sequences]

    per_impl = {}
    for impl in ("log", "scaling"):
        m = model(init_stay, init_emit, impl)
        ll = [float(m.score(np.array(s).reshape(-1, 1))) for s in sequences]
        vit = [float(m.decode(np.array(s).reshape(-1, 1), algorithm="viterbi")[0]) for s in sequences]
        trained = []
        for n in ITERATIONS:
            t = model(init_stay, init_emit, impl, n_iter=n)
            t.fit(X, lengths)
            if t.monitor_.iter != n:
                sys.exit(f"hmmlearn stopped after {t.monitor_.iter} of {n} iterations")
            band = left_right_transmat(np.diag(t.transmat_))
            if np.abs(t.transmat_ - band).max() > 1e-12:
                sys.exit("EM left the left-right structure")
            trained.append(
                {
                    "iterations": n,
                    "stay": [float(x) for x in np.diag(t.transmat_)],
                    "emit": t.emissionprob_.tolist(),
                    "history": [float(h) for h in t.monitor_.history],
                    "final_total_log_likelihood": float(t.score(X, lengths)),
                }
            )
        per_impl[impl] = (ll, vit, trained)

    (ll, vit, trained), (ll_s, vit_s, trained_s) = per_impl["log"], per_impl["scaling"]
    check_close("log-likelihood", ll, ll_s)
    check_close("viterbi", vit, vit_s)
    for a, b in zip(trained, trained_s):
        for key in ("stay", "emit", "history"):
            check_close(f"{key} after {a['iterations']}", a[key], b[key], rel=1e-8)

    fixture = {
        "source": "tools/reference/hmm/make_fixture.py",
        "hmmlearn_version": hmmlearn.__version__,
        "numpy_version": np.__version__,
        "implementation": "log",
        "seed": SEED,
        "states": STATES,
        "symbols": SYMBOLS,
        "initial": {"stay": init_stay, "emit": init_emit.tolist()},
        "sequences": sequences,
        "log_likelihood": ll,
        "viterbi_log_prob": vit,
        "trained": trained,
    }
    with open(out_path, "w") as f:
        json.dump(fixture, f, indent=1)
        f.write("\n")
    print(
        f"wrote {out_path}: {len(sequences)} sequences ({sum(lengths)} symbols), "
        f"trained for {ITERATIONS}, hmmlearn {hmmlearn.__version__}; "
        f"total log-likelihood {trained[0]['history'][0]:.4f} -> "
        f"{trained[-1]['final_total_log_likelihood']:.4f}"
    )


if __name__ == "__main__":
    main(sys.argv[1])
