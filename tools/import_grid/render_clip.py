"""Render one corpus clip: spectrogram, lip height over time, and the aligned words.

Usage (inside the import_grid environment):
    python render_clip.py CORPUS_DIR CLIP_ID ALIGN_FILE OUT.png
"""

import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "sync_check"))
from corpus_writer import SILENCE_WORDS, read_align  # noqa: E402
from wavio import read_wav_mono  # noqa: E402

FACE_FRAME_S = 0.04


def _spectrogram_db(samples, rate):
    win = int(round(0.025 * rate))
    hop = int(round(0.010 * rate))
    n_fft = 1 << (win - 1).bit_length()
    n = 1 + max(0, (len(samples) - win) // hop)
    idx = np.arange(n)[:, None] * hop + np.arange(win)[None, :]
    frames = samples[idx] * np.hanning(win)[None, :]
    power = np.abs(np.fft.rfft(frames, n=n_fft, axis=1)) ** 2
    db = 10.0 * np.log10(power + 1e-12)
    return db.T, hop / rate, rate / 2.0


def render(corpus_dir, clip_id, align_path, out_png):
    samples, rate = read_wav_mono(os.path.join(corpus_dir, clip_id + ".wav"))
    with open(os.path.join(corpus_dir, clip_id + ".csv"), newline="") as f:
        track = list(csv.DictReader(f))
    height = np.array([float(r["y66"]) - float(r["y62"]) for r in track])
    found = np.array([r.get("found", "1") == "1" for r in track])
    words = read_align(align_path)
    seconds = len(samples) / rate
    db, hop_s, nyquist = _spectrogram_db(samples, rate)

    fig, axes = plt.subplots(3, 1, figsize=(10, 6.5), sharex=True,
                             gridspec_kw={"height_ratios": [3, 2, 0.8]})
    spec, lips, band = axes
    vmax = db.max()
    spec.imshow(db, origin="lower", aspect="auto", cmap="magma", vmin=vmax - 80, vmax=vmax,
                extent=[0, db.shape[1] * hop_s, 0, nyquist / 1000.0])
    spec.set_ylabel("kHz")
    spec.set_title(f"{clip_id}: spectrogram, inner lip height (y66 - y62), GRID word alignment")

    centres = (np.arange(len(height)) + 0.5) * FACE_FRAME_S
    lips.step(centres, height, where="mid", color="tab:blue", label="lip height (25 fps)")
    if (~found).any():
        lips.plot(centres[~found], height[~found], "x", color="tab:red", label="no face (filled)")
    lips.set_ylabel("eye-corner\ndistances")
    lips.grid(alpha=0.3)
    lips.legend(loc="upper right", fontsize=8)

    for start, end, word in words:
        speech = word not in SILENCE_WORDS
        band.axvspan(start, end, color="tab:green" if speech else "0.85", alpha=0.35 if speech else 1)
        if speech:
            band.text((start + end) / 2, 0.5, word, ha="center", va="center", fontsize=10)
        for ax in (spec, lips):
            ax.axvline(start, color="white" if ax is spec else "0.5", lw=0.6, alpha=0.7)
    band.set_yticks([])
    band.set_ylabel("words")
    band.set_xlim(0, seconds)
    band.set_xlabel("time (s); face frame k covers [40k, 40k + 40) ms")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(out_png)), exist_ok=True)
    fig.savefig(out_png, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 5:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    render(*sys.argv[1:])
