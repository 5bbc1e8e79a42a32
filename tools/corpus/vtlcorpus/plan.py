"""Which clips to make, with which speaker settings: deterministic from one seed.

Speakers ("personas") are a vocal tract plus voice settings. Training uses 8 personas on 4 vocal
tracts; the test set uses 4 other personas (new F0, pitch range, rate and effort, one of them on
a vocal tract never heard in training) and sentences that are not in training. Every clip also
gets a small per-utterance jitter of its persona's settings.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .clip import ClipSpec

SENTENCES = Path(__file__).resolve().parent.parent / "sentences"


@dataclass(frozen=True)
class Persona:
    name: str
    tract: str
    f0_median: float  # Hz
    pitch_range: float  # exponent on espeak's log-F0 excursions
    rate: float  # x espeak's 175 words per minute
    effort: float  # x VocalTractLab's lung pressure


TRAIN_PERSONAS = [
    Persona("jd3-a", "jd3", 105, 1.00, 1.00, 1.00),
    Persona("f20-a", "f20", 195, 1.20, 1.05, 0.95),
    Persona("t14-a", "t14", 150, 1.00, 1.15, 0.90),
    Persona("c10-a", "c10", 240, 1.10, 1.00, 0.85),
    Persona("jd3-b", "jd3", 125, 1.40, 0.90, 1.15),
    Persona("f20-b", "f20", 225, 1.60, 0.85, 1.10),
    Persona("t14-b", "t14", 170, 1.30, 0.95, 1.05),
    Persona("c10-b", "c10", 270, 1.50, 1.20, 1.00),
]
TEST_PERSONAS = [
    Persona("m20-x", "m20", 115, 1.25, 1.10, 1.10),
    Persona("f20-x", "f20", 210, 0.80, 1.25, 1.20),
    Persona("t14-x", "t14", 140, 1.70, 0.80, 0.80),
    Persona("c10-x", "c10", 255, 0.70, 1.10, 1.15),
]
TRAIN_LISTS = range(1, 19)  # Harvard lists 1-18, each sentence by two vocal tracts
TEST_LISTS = range(19, 25)  # Harvard lists 19-24, once each
OTHER_PER_LANGUAGE = 10
JITTER = 0.04


def _read_lines(path: Path) -> list[str]:
    return [ln.rstrip("\n") for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip() and not ln.startswith("#")]


def harvard() -> list[tuple[int, str]]:
    out = []
    for ln in _read_lines(SENTENCES / "harvard_en.tsv"):
        lst, text = ln.split("\t", 1)
        out.append((int(lst), text.strip()))
    return out


def other_languages() -> list[tuple[str, str, str]]:
    """(language, text, text for espeak)."""
    out = [("de", t, t) for t in _read_lines(SENTENCES / "de.txt")]
    out += [("fr", t, t) for t in _read_lines(SENTENCES / "fr.txt")]
    for ln in _read_lines(SENTENCES / "cmn.tsv"):
        hanzi, pinyin = ln.split("\t", 1)
        out.append(("cmn", hanzi.strip(), pinyin.strip()))
    return out


def _spec(rng, cid, split, lang, text, synth, p: Persona) -> ClipSpec:
    def j(v):
        return float(round(v * (1 + rng.uniform(-JITTER, JITTER)), 4))

    return ClipSpec(
        id=cid, split=split, language=lang, text=text, synth_text=synth, speaker=p.name, tract=p.tract,
        f0_median=j(p.f0_median), pitch_range=j(p.pitch_range), rate=j(p.rate), effort=j(p.effort),
        gain_db=float(round(rng.uniform(-4.0, 2.0), 2)), lead_s=float(round(rng.uniform(0.25, 0.5), 3)),
        tail_s=float(round(rng.uniform(0.3, 0.5), 3)),
    )


def make_plan(seed: int) -> list[ClipSpec]:
    """All clips in generation order: a prefix of the list is itself a usable corpus (speakers
    interleaved; test and other-language clips spread through the run)."""
    rng = np.random.default_rng(seed)
    sentences = harvard()
    train_s = [t for lst, t in sentences if lst in TRAIN_LISTS]
    test_s = [t for lst, t in sentences if lst in TEST_LISTS]
    n_tp = len(TRAIN_PERSONAS)
    keyed: list[tuple[float, ClipSpec]] = []
    k = 0
    for rnd in range(2):
        for i, text in enumerate(train_s):
            # Second rendition by a persona on a different vocal tract (offset 1 tract, other voice).
            p = TRAIN_PERSONAS[(i + rnd * 5) % n_tp]
            k += 1
            keyed.append((rnd * len(train_s) + i, _spec(rng, f"train_en_{k:04d}", "train", "en", text, text, p)))
    for i, text in enumerate(test_s):
        p = TEST_PERSONAS[i % len(TEST_PERSONAS)]
        keyed.append((i * 3 + 0.5, _spec(rng, f"test_en_{i + 1:04d}", "test", "en", text, text, p)))
    counts: dict[str, int] = {}
    others = [o for o in other_languages()]
    chosen = []
    for lang, text, synth in others:
        counts[lang] = counts.get(lang, 0) + 1
        if counts[lang] <= OTHER_PER_LANGUAGE:
            chosen.append((lang, text, synth, counts[lang]))
    for i, (lang, text, synth, n) in enumerate(chosen):
        p = TEST_PERSONAS[i % len(TEST_PERSONAS)]
        keyed.append((i * 6 + 0.7, _spec(rng, f"test_{lang}_{n:04d}", "test", lang, text, synth, p)))
    keyed.sort(key=lambda x: x[0])
    return [s for _, s in keyed]


def plan_hash(plan: list[ClipSpec]) -> str:
    return hashlib.sha256(json.dumps([asdict(s) for s in plan], ensure_ascii=False).encode()).hexdigest()


def personas() -> dict[str, list[dict]]:
    return {"train": [asdict(p) for p in TRAIN_PERSONAS], "test": [asdict(p) for p in TEST_PERSONAS]}
