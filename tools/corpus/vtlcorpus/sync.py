"""Audio/mouth sync check on the files as written: lip area vs audio energy per 25 fps frame.

Per frame k (audio [40k, 40k+40) ms): log RMS energy of the wav, and the inner-lip polygon area
(points 60-67) from the clip CSV. The normalised cross-correlation of the two z-scored series
over lags -MAX_LAG..MAX_LAG frames must peak at lag 0. A positive lag means the mouth trails the
audio.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.io import wavfile

FRAME_S = 0.04
MAX_LAG = 4
INNER = [60, 61, 62, 63, 64, 65, 66, 67]


class SyncCheckError(ValueError):
    """A clip's files could not be read for the sync check."""


@dataclass
class SyncResult:
    lag_frames: int
    peak_corr: float
    corr_by_lag: dict[int, float]

    @property
    def ok(self) -> bool:
        return self.lag_frames == 0


def read_track(csv_path: Path) -> dict[str, np.ndarray]:
    """Columns of a clip CSV as float arrays."""
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        raise SyncCheckError(f"{csv_path}: no frames")
    head = rows[0]
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]])
    except ValueError as e:
        raise SyncCheckError(f"{csv_path}: non-numeric value ({e})") from e
    return {h: data[:, i] for i, h in enumerate(head)}


def inner_area(track: dict[str, np.ndarray]) -> np.ndarray:
    """Shoelace area of the inner-lip polygon per frame (iod^2)."""
    xs = np.stack([track[f"x{i}"] for i in INNER], axis=1)
    ys = np.stack([track[f"y{i}"] for i in INNER], axis=1)
    return 0.5 * np.abs(np.sum(xs * np.roll(ys, -1, axis=1) - np.roll(xs, -1, axis=1) * ys, axis=1))


def frame_log_energy(wav_path: Path, n_frames: int) -> np.ndarray:
    rate, x = wavfile.read(wav_path)
    x = x.astype(np.float64)
    if x.ndim > 1:
        x = x.mean(axis=1)
    hop = int(round(rate * FRAME_S))
    if len(x) < n_frames * hop:
        raise SyncCheckError(f"{wav_path}: {len(x)} samples < {n_frames} frames x {hop}")
    fr = x[: n_frames * hop].reshape(n_frames, hop)
    return np.log(np.sqrt(np.mean(fr**2, axis=1)) + 1e-3 * (np.abs(x).max() + 1e-9))


def _z(v: np.ndarray) -> np.ndarray:
    s = v.std()
    return (v - v.mean()) / s if s > 0 else v * 0.0


def check(wav_path: Path, csv_path: Path) -> SyncResult:
    """Cross-correlate lip area and log energy of one clip."""
    track = read_track(csv_path)
    area = _z(inner_area(track))
    energy = _z(frame_log_energy(wav_path, len(area)))
    n = len(area)
    corr = {}
    for lag in range(-MAX_LAG, MAX_LAG + 1):
        # area[k + lag] vs energy[k]
        if lag >= 0:
            a, e = area[lag:], energy[: n - lag]
        else:
            a, e = area[: n + lag], energy[-lag:]
        corr[lag] = float(np.mean(a * e)) if len(a) else 0.0
    best = max(corr, key=lambda k: corr[k])
    return SyncResult(best, corr[best], corr)
