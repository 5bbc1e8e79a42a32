"""Audio/mouth sync check for corpus clips.

For every clip, find the lag L (in 25 fps frames, -3..3) that maximises the Pearson correlation
between the inner lip opening and a prediction of it made from the audio alone:

    r(L) = corr(open[k + L], predicted[k])   over the frames k where both exist.

L > 0 means the mouth moves L frames later than the audio predicts (video behind audio), L < 0
that it moves earlier. A clip with |L| >= 2 is out of sync.

Audio predictor ("ridge", used when there are at least MIN_CLIPS_FOR_RIDGE clips): 26 log-mel
bands and the log energy of the 10 ms acoustic frames (25 ms Hann window, centred at 10k + 5 ms
as in the project's feature contract), averaged over the four acoustic frames each face frame
owns, stacked with +-2 face frames of context (135 numbers), mapped linearly to the lip opening
by ridge regression. The regression is cross-fitted: clips are split into 5 folds by their
position in the list and each clip is predicted by a model that never saw it, so a clip cannot
pull its own lag towards 0. The regression is fitted at lag 0 over all training clips, so it
learns the corpus-wide timing relation; the per-clip lag measures a clip's departure from it.
A model fitted on a whole corpus can be saved (the GRID importer writes report/sync_model.npz)
and applied to clips imported later ("ridge-model"). With fewer clips and no model, the
predictor is the frame log energy alone ("energy"): the mouth moves ahead of and apart from the
sound, so its lags are indicative only and no clip is excluded by them.

Run on a corpus directory: tools/sync_check/run.sh CORPUS_DIR [--report FILE]
"""

import argparse
import csv
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from wavio import read_wav_mono  # noqa: E402

FACE_FPS = 25
LAGS = tuple(range(-3, 4))
OUT_OF_SYNC_LAG = 2
N_MELS = 26
CONTEXT = 2
FOLDS = 5
RIDGE_LAMBDA = 100.0
MIN_CLIPS_FOR_RIDGE = 10


def _mel_filterbank(rate, n_fft, n_mels):
    def hz_to_mel(f):
        return 2595.0 * np.log10(1.0 + f / 700.0)

    def mel_to_hz(m):
        return 700.0 * (10.0 ** (m / 2595.0) - 1.0)

    top = min(8000.0, rate / 2.0)
    edges_hz = mel_to_hz(np.linspace(hz_to_mel(60.0), hz_to_mel(top), n_mels + 2))
    bins = np.fft.rfftfreq(n_fft, 1.0 / rate)
    bank = np.zeros((n_mels, bins.size))
    for m in range(n_mels):
        lo, mid, hi = edges_hz[m], edges_hz[m + 1], edges_hz[m + 2]
        rising = (bins - lo) / (mid - lo)
        falling = (hi - bins) / (hi - mid)
        bank[m] = np.clip(np.minimum(rising, falling), 0.0, None)
    return bank


def face_frame_features(samples, rate, n_frames):
    """(n_frames, N_MELS + 1): mean log-mel bands and log energy of each face frame's audio."""
    win = int(round(0.025 * rate))
    n_fft = 1 << (win - 1).bit_length()
    n_acoustic = 4 * n_frames
    centres = np.round((np.arange(n_acoustic) * 10.0 + 5.0) * rate / 1000.0).astype(np.int64)
    starts = centres - win // 2
    pad = win + n_fft
    padded = np.concatenate([np.zeros(pad), samples, np.zeros(pad + win)])
    idx = starts[:, None] + pad + np.arange(win)[None, :]
    frames = padded[idx] * np.hanning(win)[None, :]
    power = np.abs(np.fft.rfft(frames, n=n_fft, axis=1)) ** 2
    mel = np.log(power @ _mel_filterbank(rate, n_fft, N_MELS).T + 1e-10)
    energy = np.log(np.sum(frames**2, axis=1) + 1e-10)[:, None]
    acoustic = np.concatenate([mel, energy], axis=1)
    return acoustic.reshape(n_frames, 4, -1).mean(axis=1)


def _with_context(features):
    n = features.shape[0]
    parts = []
    for shift in range(-CONTEXT, CONTEXT + 1):
        idx = np.clip(np.arange(n) + shift, 0, n - 1)
        parts.append(features[idx])
    return np.concatenate(parts, axis=1)


def _corr(a, b):
    a = a - a.mean()
    b = b - b.mean()
    denom = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b) / denom if denom > 0 else 0.0


def lag_correlations(opening, predicted):
    """r(L) for L in LAGS; r(L) = corr(opening[k + L], predicted[k])."""
    n = len(opening)
    out = {}
    for lag in LAGS:
        k0, k1 = max(0, -lag), min(n, n - lag)
        out[lag] = _corr(opening[k0 + lag:k1 + lag], predicted[k0:k1])
    return out


def best_lag(correlations):
    """The lag with the highest correlation; ties go to the smaller |lag|."""
    return max(LAGS, key=lambda lag: (round(correlations[lag], 12), -abs(lag)))


def clip_features(clip):
    """Context-stacked features of a clip dict ('samples', 'rate', 'opening')."""
    return _with_context(face_frame_features(clip["samples"], clip["rate"], len(clip["opening"])))


def check_clips(clips, model=None):
    """clips: list of dicts with 'id', 'samples', 'rate', 'opening' (lip height per frame).
    model: a ridge model from fit_model/load_model, used for every clip instead of fitting one.

    Returns (predictor name, list of result dicts with 'id', 'lag', 'r_best', 'r_zero', 'r').
    The predictor is "ridge-model", "ridge" (cross-fitted) or "energy" (too few clips; its
    lags are indicative only, see is_reliable)."""
    feats = [clip_features(c) for c in clips]
    if model is not None:
        predictor = "ridge-model"
        predictions = [_predict(model, f) for f in feats]
    elif len(clips) >= MIN_CLIPS_FOR_RIDGE:
        predictor = "ridge"
        predictions = _cross_fitted_ridge(feats, [c["opening"] for c in clips])
    else:
        predictor = "energy"
        energy_col = CONTEXT * (N_MELS + 1) + N_MELS  # the centre frame's log energy
        predictions = [f[:, energy_col] for f in feats]
    results = []
    for clip, pred in zip(clips, predictions):
        r = lag_correlations(np.asarray(clip["opening"], dtype=np.float64), pred)
        lag = best_lag(r)
        results.append({"id": clip["id"], "lag": lag, "r_best": r[lag], "r_zero": r[0], "r": r})
    return predictor, results


def is_reliable(predictor):
    """Whether lags from this predictor are good enough to exclude clips by."""
    return predictor != "energy"


def _fit(feats, openings):
    x = np.concatenate(feats)
    y = np.concatenate([np.asarray(o, dtype=np.float64) - np.mean(o) for o in openings])
    mean, std = x.mean(axis=0), x.std(axis=0) + 1e-9
    xs = (x - mean) / std
    gram = xs.T @ xs + RIDGE_LAMBDA * np.eye(xs.shape[1])
    return {"mean": mean, "std": std, "weights": np.linalg.solve(gram, xs.T @ y)}


def _predict(model, feats):
    return ((feats - model["mean"]) / model["std"]) @ model["weights"]


def fit_model(clips):
    """A ridge model fitted on all clips, for checking clips imported later (save_model)."""
    return _fit([clip_features(c) for c in clips], [c["opening"] for c in clips])


def save_model(path, model):
    np.savez(path, n_mels=N_MELS, context=CONTEXT, **model)


def load_model(path):
    data = np.load(path)
    if int(data["n_mels"]) != N_MELS or int(data["context"]) != CONTEXT:
        raise ValueError(f"{path}: sync model made with other feature settings")
    return {k: data[k] for k in ("mean", "std", "weights")}


def _cross_fitted_ridge(feats, openings):
    folds = [i % FOLDS for i in range(len(feats))]
    predictions = [None] * len(feats)
    for fold in range(FOLDS):
        train = [i for i in range(len(feats)) if folds[i] != fold]
        test = [i for i in range(len(feats)) if folds[i] == fold]
        if not test:
            continue
        model = _fit([feats[i] for i in train], [openings[i] for i in train])
        for i in test:
            predictions[i] = _predict(model, feats[i])
    return predictions


def summarise(results):
    """Counts per lag and the share in sync, as printable lines."""
    counts = {lag: 0 for lag in LAGS}
    for r in results:
        counts[r["lag"]] += 1
    n = max(1, len(results))
    in_sync = sum(counts[lag] for lag in LAGS if abs(lag) < OUT_OF_SYNC_LAG)
    r_best = np.median([r["r_best"] for r in results]) if results else float("nan")
    lines = [
        "lag distribution (frames): "
        + ", ".join(f"{lag:+d}: {counts[lag]}" for lag in LAGS),
        f"in sync (|lag| < {OUT_OF_SYNC_LAG}): {in_sync}/{len(results)} ({100.0 * in_sync / n:.1f} %), "
        f"median peak correlation {r_best:.3f}",
    ]
    return counts, lines


def write_report(path, predictor, results, extra=None):
    """One row per clip; `extra` maps id -> dict of additional columns."""
    extra = extra or {}
    extra_cols = sorted({k for v in extra.values() for k in v})
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "predictor", "lag_frames", "r_at_lag", "r_at_0"]
                   + [f"r_lag{lag:+d}" for lag in LAGS] + ["excluded"] + extra_cols)
        for r in results:
            row = [r["id"], predictor, r["lag"], f"{r['r_best']:.4f}", f"{r['r_zero']:.4f}"]
            row += [f"{r['r'][lag]:.4f}" for lag in LAGS]
            row += [int(abs(r["lag"]) >= OUT_OF_SYNC_LAG)]
            row += [extra.get(r["id"], {}).get(c, "") for c in extra_cols]
            w.writerow(row)


def _load_corpus_clips(corpus_dir):
    clips = []
    with open(os.path.join(corpus_dir, "index.csv"), newline="") as f:
        for row in csv.DictReader(f):
            cid = row["id"]
            samples, rate = read_wav_mono(os.path.join(corpus_dir, cid + ".wav"))
            with open(os.path.join(corpus_dir, cid + ".csv"), newline="") as t:
                track = list(csv.DictReader(t))
            opening = np.array([float(r["y66"]) - float(r["y62"]) for r in track])
            clips.append({"id": cid, "samples": samples, "rate": rate, "opening": opening})
    return clips


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("corpus", help="corpus directory (with index.csv)")
    ap.add_argument("--report", help="write per-clip results to this CSV")
    ap.add_argument("--model", help="ridge model saved by an importer (report/sync_model.npz)")
    args = ap.parse_args(argv)
    clips = _load_corpus_clips(args.corpus)
    print(f"sync check: {len(clips)} clips from {args.corpus}", file=sys.stderr)
    predictor, results = check_clips(clips, load_model(args.model) if args.model else None)
    _, lines = summarise(results)
    print(f"predictor: {predictor}")
    for line in lines:
        print(line)
    for r in results:
        if abs(r["lag"]) >= OUT_OF_SYNC_LAG:
            print(f"out of sync: {r['id']} lag {r['lag']:+d} (r {r['r_best']:.3f})")
    if args.report:
        write_report(args.report, predictor, results)
        print(f"report: {args.report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
