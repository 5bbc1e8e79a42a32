"""Figure 3 of Huang et al. for one held-out GRID clip.

(A) the clip's waveform with the GRID word alignment; (B) lip height of the recorded face against
the synthesised one before smoothing; (C) the same after smoothing. In (B) and (C) every
synthesised frame is marked by the model that produced it, as in the paper: + silence,
square = sequence HMM, circle = state HMM.

The synthesised tracks come from the project CLI (`lipsync synth --no-refine`, run twice:
default and `--no-smooth`); the recorded lip height is y66 - y62 from the corpus CSV (eye-corner units);
words come from the GRID .align file (times in 1/25000 s).
"""

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import wave

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

FACE_FPS = 25.0
ALIGN_UNITS_PER_SECOND = 25000.0
MARKERS = {
    "silence": dict(marker="+", s=36, label="silence"),
    "sequence": dict(marker="s", s=18, facecolors="none", label="sequence HMM"),
    "state": dict(marker="o", s=22, facecolors="none", label="state HMM"),
}


class InputError(Exception):
    """An input file is missing or malformed; the message names the file and line."""


def shared_data(repo):
    env = os.environ.get("LIPSYNC_SHARED_DATA")
    return env if env else os.path.join(repo, "..", "shared", "data")


def read_csv_rows(path):
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as e:
        raise InputError(f"{path}: {e.strerror}") from e


def column(rows, name, path, convert=float):
    out = []
    for line, row in enumerate(rows, start=2):
        value = row.get(name)
        if value is None:
            raise InputError(f"{path}: no column '{name}'")
        try:
            out.append(convert(value))
        except ValueError as e:
            raise InputError(f"{path}:{line}: bad {name} value {value!r}") from e
    return out


def recorded_lip_height(path):
    rows = read_csv_rows(path)
    frames = np.array(column(rows, "frame", path, int))
    height = np.array(column(rows, "y66", path)) - np.array(column(rows, "y62", path))
    found = np.array(column(rows, "found", path, int)) == 1
    return frames / FACE_FPS, height, found


def synthesised(path):
    rows = read_csv_rows(path)
    return (
        np.array(column(rows, "time_s", path)),
        np.array(column(rows, "lip_height", path)),
        np.array(column(rows, "source", path, str)),
    )


def words(path):
    out = []
    try:
        with open(path) as f:
            for line, text in enumerate(f, start=1):
                parts = text.split()
                if not parts:
                    continue
                if len(parts) != 3:
                    raise InputError(f"{path}:{line}: expected 'start end word', got {text!r}")
                try:
                    start, end = (int(p) / ALIGN_UNITS_PER_SECOND for p in parts[:2])
                except ValueError as e:
                    raise InputError(f"{path}:{line}: bad time in {text!r}") from e
                out.append((start, end, parts[2]))
    except OSError as e:
        raise InputError(f"{path}: {e.strerror}") from e
    return out


def waveform(path):
    try:
        with wave.open(path) as w:
            rate, channels, width = w.getframerate(), w.getnchannels(), w.getsampwidth()
            raw = w.readframes(w.getnframes())
    except (OSError, wave.Error) as e:
        raise InputError(f"{path}: {e}") from e
    if width != 2:
        raise InputError(f"{path}: {8 * width}-bit samples, expected 16-bit PCM")
    samples = np.frombuffer(raw, dtype="<i2").reshape(-1, channels).mean(axis=1) / 32768.0
    return np.arange(len(samples)) / rate, samples


def run_cli(binary, wav, model, out, extra):
    # The paper's figure shows the HMM decoder and its smoothing: the refiners (beyond the
    # paper) would blur the before/after-smoothing comparison.
    cmd = [binary, "synth", wav, "--model", model, "--no-refine", "--out", out, *extra]
    print("running:", " ".join(cmd))
    try:
        result = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as e:
        raise InputError(f"{binary}: {e.strerror} (build it with cargo build --release)") from e
    if result.returncode != 0:
        raise InputError(f"{' '.join(cmd)} failed:\n{result.stderr.strip()}")
    print(" ", result.stdout.strip())


def shade_words(ax, spans, label):
    for i, (start, end, word) in enumerate(spans):
        if word == "sil":
            continue
        ax.axvspan(start, end, color="0.92" if i % 2 else "0.85", zorder=0, lw=0)
        if label:
            ax.text((start + end) / 2, 0.97, word, transform=ax.get_xaxis_transform(),
                    ha="center", va="top", fontsize=9)


def panel(ax, title, spans, rec, syn):
    t_rec, h_rec, found = rec
    t_syn, h_syn, source = syn
    shade_words(ax, spans, label=False)
    ax.plot(t_rec, h_rec, color="black", lw=1.4, label="recorded")
    if not found.all():
        ax.plot(t_rec[~found], h_rec[~found], "x", color="0.5", ms=4, label="recorded (no face)")
    ax.plot(t_syn, h_syn, color="tab:red", lw=1.0, label="synthesised")
    for kind, style in MARKERS.items():
        sel = source == kind
        if sel.any():
            ax.scatter(t_syn[sel], h_syn[sel], color="tab:red", lw=0.9, zorder=3,
                       **{k: v for k, v in style.items()})
    err = h_syn[: len(h_rec)] - h_rec[: len(h_syn)]
    corr = np.corrcoef(h_syn[: len(h_rec)], h_rec[: len(h_syn)])[0, 1]
    ax.set_title(f"{title}   (RMS error {np.sqrt(np.mean(err ** 2)):.3f}, r = {corr:.2f})",
                 loc="left", fontsize=10)
    ax.set_ylabel("lip height\n(eye-corner units)")
    ax.grid(alpha=0.3)
    return np.sqrt(np.mean(err ** 2)), corr


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--repo", default=os.getcwd())
    p.add_argument("--clip", default="s1_bbaf3s")
    p.add_argument("--corpus", help="corpus folder (default <repo>/corpora/grid_s1, where tools/import_grid/run.sh builds it)")
    p.add_argument("--binary", help="lipsync binary (default <repo>/target/release/lipsync)")
    p.add_argument("--model", help="model (default <repo>/models/default.lsm)")
    p.add_argument("--soft", help="pass --soft T to the CLI (0 = the paper's hard decision)")
    p.add_argument("--out", required=True)
    a = p.parse_args()

    repo = os.path.abspath(a.repo)
    corpus = a.corpus or os.path.join(repo, "corpora", "grid_s1")
    binary = a.binary or os.path.join(repo, "target", "release", "lipsync")
    model = a.model or os.path.join(repo, "models", "default.lsm")
    wav = os.path.join(corpus, f"{a.clip}.wav")
    align = os.path.join(shared_data(repo), "grid_s1", "clips", f"{a.clip}.align")
    extra = ["--soft", a.soft] if a.soft is not None else []

    index = read_csv_rows(os.path.join(corpus, "index.csv"))
    info = next((r for r in index if r.get("id") == a.clip), None)
    if info is None:
        raise InputError(f"{corpus}/index.csv: no clip {a.clip}")
    if info.get("split") != "test":
        print(f"warning: {a.clip} is in the '{info.get('split')}' split, not held out", file=sys.stderr)

    with tempfile.TemporaryDirectory() as tmp:
        smooth_csv, raw_csv = os.path.join(tmp, "smooth.csv"), os.path.join(tmp, "raw.csv")
        run_cli(binary, wav, model, smooth_csv, extra)
        run_cli(binary, wav, model, raw_csv, extra + ["--no-smooth"])
        smooth, raw = synthesised(smooth_csv), synthesised(raw_csv)
    rec = recorded_lip_height(os.path.join(corpus, f"{a.clip}.csv"))
    spans = words(align)
    t_wav, samples = waveform(wav)

    fig, axes = plt.subplots(3, 1, figsize=(11, 8.5), sharex=True,
                             gridspec_kw=dict(height_ratios=[1, 1.6, 1.6]))
    ax = axes[0]
    shade_words(ax, spans, label=True)
    ax.plot(t_wav, samples, color="0.25", lw=0.4)
    ax.set_ylim(-1.15 * np.abs(samples).max(), 1.35 * np.abs(samples).max())
    ax.set_yticks([])
    ax.set_title(f"A   {a.clip}: \"{info.get('text', '')}\" (GRID s1, test split)",
                 loc="left", fontsize=10)
    stats_raw = panel(axes[1], "B   before smoothing", spans, rec, raw)
    stats_smooth = panel(axes[2], "C   after smoothing", spans, rec, smooth)
    axes[1].legend(loc="upper right", fontsize=8, ncol=5)
    axes[2].set_xlabel("time (s)")
    axes[2].set_xlim(0, max(t_wav[-1], rec[0][-1] + 1 / FACE_FPS))
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}: before smoothing RMS {stats_raw[0]:.4f} r {stats_raw[1]:.3f}; "
          f"after smoothing RMS {stats_smooth[0]:.4f} r {stats_smooth[1]:.3f}")


if __name__ == "__main__":
    try:
        main()
    except InputError as e:
        sys.exit(f"figure3: {e}")
