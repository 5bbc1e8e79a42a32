"""Audio/mouth sync check on the files as written: lip area vs audio energy.

Mouth: the square root of the inner-lip polygon area (points 60-67) of each 25 fps CSV row (an
aperture size, closer to linear in its effect on the sound than the area), placed at the frame
centre 40k + 20 ms and interpolated linearly. Audio: log RMS energy over 40 ms windows every
5 ms. The normalised cross-correlation of the two z-scored series over lags of -120..120 ms gives
the lag of its peak (refined by a parabola); positive = the mouth trails the audio. The clip
passes when that lag rounds to 0 frames (|lag| < 20 ms). Measuring the lag on a 5 ms grid
instead of the 40 ms frame grid keeps the peak from jumping a whole frame on a flat maximum.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.io import wavfile

FRAME_S = 0.04
HOP_S = 0.005
MAX_LAG_S = 0.12
INNER = [60, 61, 62, 63, 64, 65, 66, 67]


# Corpus verdict. A whole-corpus offset shows in the median lag: a 1-frame shift moves it by
# ~27 ms, while the per-clip lags of a correct corpus scatter by a few ms around 0.
MEDIAN_LAG_LIMIT_MS = 10.0
# Some clips miss lag 0 by content, not by offset (tongue closures with open lips, nasal murmur
# behind closed lips): 18 of the 450 clips of the full corpus (4 %). More misses than chance
# allows at that rate, or more than 10 % of a large corpus, fail the check.
CONTENT_MISS_RATE = 18 / 450
MAX_CLIP_FAIL_SHARE = 0.10
# Misses that chance alone exceeds with at most this probability are allowed.
MISS_ALLOWANCE_QUANTILE = 0.99


class SyncCheckError(ValueError):
    """A clip's files could not be read for the sync check."""


@dataclass
class SyncResult:
    """Lag of the lip-area / energy cross-correlation peak of one clip."""

    lag_ms: float
    peak_corr: float
    corr_by_lag_ms: dict[int, float]

    @property
    def lag_frames(self) -> int:
        return int(round(self.lag_ms / (FRAME_S * 1000)))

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
    if data.shape[1] != len(head):
        raise SyncCheckError(f"{csv_path}: {data.shape[1]} values per row, header has {len(head)}")
    return {h: data[:, i] for i, h in enumerate(head)}


def inner_area(track: dict[str, np.ndarray]) -> np.ndarray:
    """Shoelace area of the inner-lip polygon per frame (iod^2)."""
    xs = np.stack([track[f"x{i}"] for i in INNER], axis=1)
    ys = np.stack([track[f"y{i}"] for i in INNER], axis=1)
    return 0.5 * np.abs(np.sum(xs * np.roll(ys, -1, axis=1) - np.roll(xs, -1, axis=1) * ys, axis=1))


def _read_wav(wav_path: Path, n_frames: int) -> tuple[int, np.ndarray]:
    rate, x = wavfile.read(wav_path)
    x = x.astype(np.float64)
    if x.ndim > 1:
        x = x.mean(axis=1)
    need = int(round(n_frames * FRAME_S * rate))
    if len(x) < need:
        raise SyncCheckError(f"{wav_path}: {len(x)} samples < {n_frames} frames of {FRAME_S * 1000:.0f} ms")
    return rate, x


def energy_track(x: np.ndarray, rate: int, n_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """(times, log RMS) over 40 ms windows every 5 ms, centres from 20 ms to the last frame's."""
    win = int(round(FRAME_S * rate))
    t = np.arange(FRAME_S / 2, n_frames * FRAME_S - FRAME_S / 2 + 1e-9, HOP_S)
    starts = np.clip((t * rate).astype(int) - win // 2, 0, len(x) - win)
    c = np.concatenate([[0.0], np.cumsum(x * x)])
    rms = np.sqrt((c[starts + win] - c[starts]) / win)
    return t, np.log(rms + 1e-3 * (np.abs(x).max() + 1e-9))


def _z(v: np.ndarray) -> np.ndarray:
    s = v.std()
    return (v - v.mean()) / s if s > 0 else v * 0.0


def lag_of(mouth: np.ndarray, x: np.ndarray, rate: int) -> SyncResult:
    """Cross-correlate a per-frame mouth series with the audio's energy."""
    n = len(mouth)
    t, e = energy_track(x, rate, n)
    m = _z(np.interp(t, np.arange(n) * FRAME_S + FRAME_S / 2, mouth))
    e = _z(e)
    max_k = int(round(MAX_LAG_S / HOP_S))
    corr = np.zeros(2 * max_k + 1)
    for i, k in enumerate(range(-max_k, max_k + 1)):
        a, b = (m[k:], e[: len(e) - k]) if k >= 0 else (m[:k], e[-k:])
        corr[i] = float(np.mean(a * b)) if len(a) else 0.0
    i = int(np.argmax(corr))
    off = 0.0
    if 0 < i < len(corr) - 1:
        d = corr[i - 1] - 2 * corr[i] + corr[i + 1]
        off = 0.5 * (corr[i - 1] - corr[i + 1]) / d if d != 0 else 0.0
    lag_ms = (i - max_k + off) * HOP_S * 1000
    by = {int(round((k) * HOP_S * 1000)): float(corr[j]) for j, k in enumerate(range(-max_k, max_k + 1)) if k % 4 == 0}
    return SyncResult(float(lag_ms), float(corr[i]), by)


def mouth_series(track: dict[str, np.ndarray]) -> np.ndarray:
    """The mouth series the check uses: sqrt of the inner-lip area."""
    return np.sqrt(inner_area(track))


def check(wav_path: Path, csv_path: Path) -> SyncResult:
    """Sync check of one clip from its files."""
    track = read_track(csv_path)
    mouth = mouth_series(track)
    rate, x = _read_wav(wav_path, len(mouth))
    return lag_of(mouth, x, rate)


def allowed_misses(n_clips: int) -> int:
    """Clips that may miss lag 0 in a correct corpus of `n_clips`: the 99th percentile of the
    content misses (binomial at CONTENT_MISS_RATE), or 10 % of the clips, whichever is more.
    A 4-clip first try may so have 1 miss (chance: 15 %), the full 450 clips 45."""
    from scipy.stats import binom

    by_chance = int(binom.ppf(MISS_ALLOWANCE_QUANTILE, n_clips, CONTENT_MISS_RATE)) if n_clips else 0
    return max(int(MAX_CLIP_FAIL_SHARE * n_clips), by_chance)


@dataclass
class CorpusVerdict:
    """The corpus-level sync verdict and the lines that explain it."""

    ok: bool
    median_ok: bool
    misses_ok: bool
    allowed_misses: int
    lines: list[str]


def corpus_verdict(lags_ms: list[float]) -> CorpusVerdict:
    """Passes when the median lag is within MEDIAN_LAG_LIMIT_MS and no more clips miss lag 0 than
    allowed_misses. With one or two clips the median is the clips' own lag, so there any miss
    fails: a single clip cannot tell content from an offset."""
    n = len(lags_ms)
    misses = sum(1 for lag in lags_ms if round(lag / (FRAME_S * 1000)) != 0)
    allowed = allowed_misses(n)
    median = float(np.median(lags_ms)) if n else float("nan")
    median_ok = n > 0 and abs(median) <= MEDIAN_LAG_LIMIT_MS
    misses_ok = misses <= allowed
    lines = [
        f"median lag {median:+.1f} ms (limit +-{MEDIAN_LAG_LIMIT_MS:.0f} ms): " + ("ok" if median_ok else "FAILED, the corpus is offset"),
        f"{misses} of {n} clips off lag 0, {allowed} allowed (content misses {CONTENT_MISS_RATE:.0%} of a correct "
        f"corpus, 99th percentile for {n} clips, at least {MAX_CLIP_FAIL_SHARE:.0%}): " + ("ok" if misses_ok else "FAILED"),
    ]
    return CorpusVerdict(median_ok and misses_ok, median_ok, misses_ok, allowed, lines)
