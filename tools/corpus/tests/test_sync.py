import csv

import numpy as np
from scipy.io import wavfile

from vtlcorpus import face, sync


def _write_clip(tmp_path, opening, shift_frames=0):
    """A synthetic clip: a 150 Hz buzz whose loudness follows ``opening`` per 40 ms frame, and a
    CSV whose inner-lip opening follows the same pattern shifted by ``shift_frames``."""
    rate, hop = 44100, 1764
    n = len(opening)
    env = np.repeat(opening, hop)
    t = np.arange(n * hop) / rate
    wav = (0.3 * env * np.sign(np.sin(2 * np.pi * 150 * t)) * 32767).astype(np.int16)
    wavfile.write(tmp_path / "c.wav", rate, wav)
    shifted = np.roll(opening, shift_frames)
    with open(tmp_path / "c.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(face.csv_header())
        for k in range(n):
            h = 0.1 * shifted[k]
            p = {i: (0.0, 0.9) for i in face.CSV_IDS}
            p.update({60: (-0.2, 0.9), 64: (0.2, 0.9), 61: (-0.1, 0.9 - h / 2), 62: (0.0, 0.9 - h / 2),
                      63: (0.1, 0.9 - h / 2), 65: (0.1, 0.9 + h / 2), 66: (0.0, 0.9 + h / 2), 67: (-0.1, 0.9 + h / 2)})
            w.writerow(face.csv_row(k, p))
    return tmp_path / "c.wav", tmp_path / "c.csv"


def _syllables(n=80, seed=3):
    rng = np.random.default_rng(seed)
    o = np.zeros(n)
    k = 5
    while k < n - 8:
        d = int(rng.integers(2, 6))
        o[k : k + d] = rng.uniform(0.4, 1.0)
        k += d + int(rng.integers(1, 4))
    return o


def test_aligned_clip_peaks_at_lag_zero(tmp_path):
    r = sync.check(*_write_clip(tmp_path, _syllables()))
    assert r.ok and r.lag_frames == 0 and r.peak_corr > 0.8


def test_mouth_two_frames_late_is_caught(tmp_path):
    r = sync.check(*_write_clip(tmp_path, _syllables(), shift_frames=2))
    assert not r.ok and r.lag_frames == 2 and 70 < r.lag_ms < 90


def test_one_frame_early_mouth_is_caught(tmp_path):
    r = sync.check(*_write_clip(tmp_path, _syllables(seed=5), shift_frames=-1))
    assert r.lag_frames == -1


def test_small_runs_allow_the_content_misses_chance_gives():
    # 18 of 450 clips of a correct corpus miss lag 0 by content: 1 in 4 happens 15 % of the time.
    assert sync.allowed_misses(4) == 1
    assert sync.allowed_misses(20) == 3
    assert sync.allowed_misses(450) == 45
    first_try = sync.corpus_verdict([-0.3, -0.3, -40.0, 1.0])
    assert first_try.ok and first_try.allowed_misses == 1
    assert not sync.corpus_verdict([-0.3, -41.0, -40.0, 1.0]).ok


def test_an_offset_corpus_fails_on_its_median_at_any_size():
    # A 1-frame shift of every track moves the lags by about 27 ms (docs/articulatory-corpus.md).
    shifted = [27.0 + d for d in (-12.0, -5.0, 0.0, 4.0, 9.0, -2.0)]
    verdict = sync.corpus_verdict(shifted[:4])
    assert not verdict.median_ok and not verdict.ok
    assert not sync.corpus_verdict(shifted).ok
    # One or two clips: the median is the clips' own lag, so a miss cannot pass.
    assert not sync.corpus_verdict([-40.0]).ok
    assert not sync.corpus_verdict([0.0, -40.0]).ok
    assert sync.corpus_verdict([2.0]).ok
