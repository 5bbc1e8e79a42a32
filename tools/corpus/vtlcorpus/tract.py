"""VocalTractLab segments -> one tract-state sequence for a whole clip.

A pause inside an utterance is voiced through by VocalTractLab (lungs and phonation go on), so
the utterance is split at pauses of ``PHRASE_BREAK_S`` or more; each phrase is synthesised to a
gestural score and a tract sequence on its own and the phrases are laid on one timeline. The gaps
are cross-faded and silent (no lung pressure). In silences the mouth is blended to a closed rest
posture (VocalTractLab would hold the last vowel ~1 cm open).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .face import REST
from .phonemes import Segment

SAMPLE_RATE = 44100
SAMPLES_PER_STATE = 110
STATE_RATE = SAMPLE_RATE / SAMPLES_PER_STATE  # 400.909 Hz, not 400
PHRASE_BREAK_S = 0.12
LEAD_S, TAIL_S = 0.08, 0.10  # silence VocalTractLab gets around each phrase
# Where lung pressure is below this share of the clip's peak, the voice has faded: the mouth goes
# to rest from there (a real speaker closes the mouth as the breath ends, and the audio is made
# from the same closing states, so sound and mouth stay consistent).
SPEECH_PR_SHARE = 0.25
REST_MARGIN_S, REST_RAMP_S = 0.0, 0.05
TRACT_NAMES = "HX HY JX JA LP LD VS VO TCX TCY TTX TTY TBX TBY TRX TRY TS1 TS2 TS3".split()
PR = 1


class TractError(RuntimeError):
    """VocalTractLab failed on a segment sequence."""


@dataclass
class Phrase:
    start_s: float  # clip time of the first phoneme
    segments: list[Segment]


def split_phrases(segments: list[Segment], start_s: float) -> list[Phrase]:
    """Split at long pauses; short pauses inside a phrase go to their neighbours."""
    phrases: list[Phrase] = []
    cur: list[Segment] = []
    t = start_s
    cur_start = t
    pending = 0.0
    for s in segments:
        if s.symbol is None and s.duration_s >= PHRASE_BREAK_S:
            if cur:
                phrases.append(Phrase(cur_start, cur))
            cur = []
            t += s.duration_s + pending
            pending = 0.0
            cur_start = t
            continue
        if s.symbol is None:
            if cur:
                last = cur[-1]
                cur[-1] = Segment(last.symbol, last.duration_s + s.duration_s / 2, last.source)
                pending = s.duration_s / 2
            else:
                cur_start += s.duration_s
            t += s.duration_s
            continue
        cur.append(Segment(s.symbol, s.duration_s + pending, s.source))
        t += s.duration_s
        pending = 0.0
    if cur:
        phrases.append(Phrase(cur_start, cur))
    return phrases


def parse_tract_file(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """VocalTractLab tract sequence file -> (glottis N x 11, tract N x 19)."""
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    try:
        n = int(lines[1])
        g = np.array([[float(v) for v in lines[2 + 2 * i].split()] for i in range(n)])
        t = np.array([[float(v) for v in lines[3 + 2 * i].split()] for i in range(n)])
    except (IndexError, ValueError) as e:
        raise TractError(f"{path}: malformed tract sequence ({e})") from e
    if t.shape[1] != 19 or g.shape[1] != 11:
        raise TractError(f"{path}: expected 11 glottis + 19 tract params, got {g.shape[1]} + {t.shape[1]}")
    return g, t


def phrase_states(vtl, segs: list[Segment], lead_s: float, tail_s: float, work: Path) -> tuple[np.ndarray, np.ndarray]:
    """One phrase through VocalTractLab's segment -> gesture -> tract-sequence rules."""
    seg_file, ges_file, tract_file = work / "p.seg", work / "p.ges", work / "p.tract"
    with open(seg_file, "w") as f:
        f.write(f"name = ; duration_s = {lead_s:.6f};\n")
        for s in segs:
            f.write(f"name = {s.symbol}; duration_s = {s.duration_s:.6f};\n")
        f.write(f"name = ; duration_s = {tail_s:.6f};\n")
    vtl.phoneme_file_to_gesture_file(str(seg_file), str(ges_file))
    vtl.gesture_file_to_motor_file(str(ges_file), str(tract_file))
    g, t = parse_tract_file(tract_file)
    for p in (seg_file, ges_file, tract_file):
        os.remove(p)
    return g, t


def clip_states(vtl, phrases: list[Phrase], total_s: float, work: Path) -> tuple[np.ndarray, np.ndarray]:
    """Lay all phrases on one timeline of ``total_s`` seconds; returns (glottis, tract)."""
    n = int(np.ceil(total_s * STATE_RATE)) + 2
    placed: list[tuple[int, np.ndarray, np.ndarray]] = []
    for i, ph in enumerate(phrases):
        gap_before = ph.start_s - (phrases[i - 1].start_s + sum(s.duration_s for s in phrases[i - 1].segments)) if i else ph.start_s
        end = ph.start_s + sum(s.duration_s for s in ph.segments)
        gap_after = (phrases[i + 1].start_s - end) if i + 1 < len(phrases) else total_s - end
        lead = min(LEAD_S, 0.45 * gap_before)
        tail = min(TAIL_S, 0.45 * gap_after)
        g, t = phrase_states(vtl, ph.segments, lead, tail, work)
        s0 = int(round((ph.start_s - lead) * STATE_RATE))
        s0 = max(0, s0)
        if placed and s0 < placed[-1][0] + len(placed[-1][1]):
            s0 = placed[-1][0] + len(placed[-1][1])
        m = min(len(g), n - s0)
        placed.append((s0, g[:m], t[:m]))
    if not placed:
        raise TractError("no phrase to synthesise")
    glottis = np.zeros((n, 11))
    tract = np.zeros((n, 19))
    # Fill the silences: hold/cross-fade tract params, no lung pressure.
    prev_end, prev_g, prev_t = 0, placed[0][1][0], placed[0][2][0]
    for s0, g, t in placed:
        if s0 > prev_end:
            k = np.linspace(0.0, 1.0, s0 - prev_end)[:, None]
            tract[prev_end:s0] = (1 - k) * prev_t + k * t[0]
            glottis[prev_end:s0] = prev_g
            glottis[prev_end:s0, PR] = 0.0
        glottis[s0 : s0 + len(g)] = g
        tract[s0 : s0 + len(t)] = t
        prev_end, prev_g, prev_t = s0 + len(g), g[-1], t[-1]
    if prev_end < n:
        tract[prev_end:] = prev_t
        glottis[prev_end:] = prev_g
        glottis[prev_end:, PR] = 0.0
    return glottis, tract


def rest_in_silence(glottis: np.ndarray, tract: np.ndarray) -> np.ndarray:
    """Blend jaw and lips to the closed rest posture where the voice has faded.

    Weight 1 at least REST_MARGIN_S + REST_RAMP_S from any state with speech-level lung
    pressure, ramping linearly to 0 at REST_MARGIN_S from it. Returns a new tract array.
    """
    airflow = glottis[:, PR] >= SPEECH_PR_SHARE * glottis[:, PR].max()
    n = len(airflow)
    dist = np.full(n, np.inf)
    idx = np.flatnonzero(airflow)
    if idx.size:
        pos = np.arange(n)
        nxt = np.searchsorted(idx, pos)
        left = np.where(nxt > 0, pos - idx[np.clip(nxt - 1, 0, idx.size - 1)], np.inf)
        right = np.where(nxt < idx.size, idx[np.clip(nxt, 0, idx.size - 1)] - pos, np.inf)
        dist = np.minimum(left, right) / STATE_RATE
    w = np.clip((dist - REST_MARGIN_S) / REST_RAMP_S, 0.0, 1.0)
    out = tract.copy()
    for name, v in REST.items():
        j = TRACT_NAMES.index(name)
        out[:, j] = (1 - w) * tract[:, j] + w * v
    return out
