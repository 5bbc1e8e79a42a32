"""One clip as a PNG: spectrogram, lip height and width, and the VTL phoneme segments."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.io import wavfile  # noqa: E402
from scipy.signal import spectrogram  # noqa: E402

from .sync import inner_area, read_track  # noqa: E402


def render(corpus: Path, clip_id: str, png: Path) -> None:
    """Draw clip ``clip_id`` of ``corpus`` into ``png``."""
    rate, x = wavfile.read(corpus / f"{clip_id}.wav")
    x = x.astype(np.float64) / 32768.0
    trk = read_track(corpus / f"{clip_id}.csv")
    meta = json.loads((corpus / "meta" / f"{clip_id}.json").read_text())
    t_frames = trk["frame"] * 0.04 + 0.02
    height = trk["y66"] - trk["y62"]
    width = trk["x54"] - trk["x48"]
    chin = trk["y8"] - trk["y8"].min()
    f, t, s = spectrogram(x, rate, nperseg=1024, noverlap=1024 - 220)
    keep = f <= 6000
    fig, axes = plt.subplots(3, 1, figsize=(12, 7.5), sharex=True, gridspec_kw={"height_ratios": [2.2, 1.6, 0.8]})
    ax = axes[0]
    ax.pcolormesh(t, f[keep] / 1000, 10 * np.log10(s[keep] + 1e-12), shading="auto", cmap="magma", vmin=-110, vmax=-30)
    spec = meta["spec"]
    ax.set_ylabel("kHz")
    ax.set_title(f"{clip_id}  [{spec['tract']}, F0 {spec['f0_median']:.0f} Hz, rate x{spec['rate']:.2f}]  \"{spec['text']}\"", fontsize=9)
    ax = axes[1]
    ax.plot(t_frames, height, "o-", ms=3, label="lip height y66-y62 (iod)")
    ax.plot(t_frames, width - np.median(width), "s-", ms=3, label="lip width x54-x48 minus median (iod)")
    ax.plot(t_frames, chin, "-", lw=1, label="chin drop y8 (iod)")
    area = inner_area(trk)
    env = np.log(np.sqrt(np.mean(x[: len(trk['frame']) * 1764].reshape(-1, 1764) ** 2, axis=1)) + 1e-4)
    env = (env - env.min()) / (env.max() - env.min() + 1e-9) * max(height.max(), 1e-3)
    ax.plot(t_frames, env, color="gray", lw=1, alpha=0.7, label="log energy (scaled)")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_ylabel("iod")
    ax.grid(alpha=0.3)
    ax = axes[2]
    for sym, start, dur, _src in meta["segments"]:
        if sym:
            ax.axvspan(start, start + dur, color="C0" if sym[0] in "aeiouEIOUY269@y" else "C1", alpha=0.25)
            ax.text(start + dur / 2, 0.5, sym, ha="center", va="center", fontsize=7)
    ax.set_yticks([])
    ax.set_xlabel("s")
    ax.set_xlim(0, len(x) / rate)
    from .sync import check

    sync = check(corpus / f"{clip_id}.wav", corpus / f"{clip_id}.csv")
    ax.set_title(f"VocalTractLab segments (vowels blue); sync: lip area vs energy peak at {sync.lag_ms:+.0f} ms "
                 f"({sync.lag_frames} frames), r {sync.peak_corr:.2f}; "
                 f"inner area max {area.max():.4f} iod²", fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
