"""IPA phoneme names from espeak-ng -> VocalTractLab (JD3) segment symbols.

JD3 is a German speaker: it has no /w/, no approximant /r/ and none of the English vowels
ae, wedge, NURSE, eI, oU. The table maps those to the nearest JD3 gestures (see
docs/articulatory-corpus.md). Every name must map: an unknown symbol raises
``UnknownPhonemeError`` because VocalTractLab would silently turn it into a pause.
"""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass

# Everything JD3's segment-to-gesture rules know (vowels, diphthongs, consonants).
VTL_VOWELS = frozenset(
    "a: e: i: o: u: E: 2: y: a e i o u E 2 y I O U 9 Y @ 6".split()
)
VTL_DIPHTHONGS = frozenset(
    "aI aU OY i:6 i6 I6 y:6 y6 Y6 e:6 e6 E6 E:6 2:6 26 96 a:6 a6 u:6 u6 U6 o:6 o6 O6".split()
)
VTL_CONSONANTS = frozenset("? p b t d k g f v T D s z S Z C j x r R h pf ts tS dZ m n N l".split())
VTL_SYMBOLS = VTL_VOWELS | VTL_DIPHTHONGS | VTL_CONSONANTS

# One espeak IPA name -> one or more VTL symbols. A sequence splits the espeak duration by the
# weights in SPLIT_WEIGHTS (default: equal shares).
COMMON: dict[str, tuple[str, ...]] = {
    # vowels
    "i": ("i",), "iː": ("i:",), "ɪ": ("I",), "ᵻ": ("I",), "i̪": ("I",),
    "e": ("e",), "eː": ("e:",), "ɛ": ("E",), "ɛː": ("E:",), "æ": ("E",),
    "a": ("a",), "aː": ("a:",), "ɑ": ("a",), "ɑː": ("a:",), "ɐ": ("6",), "ʌ": ("a",),
    "ɔ": ("O",), "ɔː": ("O",), "ɒ": ("O",), "o": ("o",), "oː": ("o:",),
    "u": ("u",), "uː": ("u:",), "ʊ": ("U",),
    "y": ("y",), "yː": ("y:",), "ʏ": ("Y",), "ø": ("2",), "øː": ("2:",), "œ": ("9",),
    "ə": ("@",), "ɚ": ("6",), "ɜː": ("@",), "ɜ": ("6",),
    # French nasal vowels: JD3 has no nasal vowel targets; the oral vowel keeps the mouth shape.
    "ɑ̃": ("a",), "ɔ̃": ("o",), "ɛ̃": ("E",), "œ̃": ("9",),
    # diphthongs
    "aɪ": ("aI",), "aʊ": ("aU",), "ɔɪ": ("OY",), "ɔø": ("OY",), "eɪ": ("e", "I"), "oʊ": ("o", "U"),
    "iə": ("i", "@"), "aɪɚ": ("aI", "6"), "ɪɹ": ("I6",), "ɛɹ": ("E6",), "ʊɹ": ("U6",),
    "ɑːɹ": ("a:6",), "ɔːɹ": ("O6",), "oːɹ": ("o:6",), "əl": ("@", "l"),
    # consonants
    "p": ("p",), "b": ("b",), "t": ("t",), "d": ("d",), "k": ("k",), "ɡ": ("g",), "g": ("g",),
    "ʔ": ("?",), "f": ("f",), "v": ("v",), "θ": ("T",), "ð": ("D",), "s": ("s",), "z": ("z",),
    "ʃ": ("S",), "ʒ": ("Z",), "ç": ("C",), "x": ("x",), "χ": ("x",), "h": ("h",),
    "tʃ": ("tS",), "dʒ": ("dZ",), "ts": ("ts",), "pf": ("pf",),
    "m": ("m",), "n": ("n",), "n̩": ("n",), "ŋ": ("N",), "l": ("l",), "j": ("j",),
    "ɹ": ("R",), "ʁ": ("R",), "r": ("r",), "ɾ": ("d",),
    # /w/ has no JD3 gesture: a short /u/ rounds the lips (capped in duration, see W_MAX_S).
    "w": ("u",),
}

# Per-language overrides of COMMON.
LANGUAGE: dict[str, dict[str, tuple[str, ...]]] = {
    "en": {},
    # German espeak writes the tapped /r/ as ɾ: JD3's uvular R is the native sound.
    "de": {"ɾ": ("R",)},
    "fr": {},
    # Mandarin (espeak's cmn names): aspirated stops map to JD3's (already aspirated) stops,
    # retroflex and alveolo-palatal sibilants to the postalveolar ones.
    "cmn": {
        "ai": ("aI",), "ei": ("e", "I"), "ou": ("o", "U"), "ɑu": ("aU",), "iou": ("i", "o", "U"),
        "iɑ": ("i", "a"), "iɛ": ("i", "E"), "ua": ("u", "a"), "uo": ("u", "o"), "uə": ("u", "@"),
        "yæ": ("y", "E"), "yɛ": ("y", "E"), "onɡ": ("U", "N"), "o-": ("o",),
        "ph": ("p",), "th": ("t",), "kh": ("k",), "ts.": ("tS",), "ts.h": ("tS",), "s.": ("S",),
        "ʐ": ("Z",), "tɕ": ("tS",), "tɕh": ("tS",), "ɕ": ("S",), "tsh": ("ts",), "ʲ": ("j",),
    },
}

# Duration shares of split names (the first part of a falling diphthong carries more).
SPLIT_WEIGHTS: dict[int, tuple[float, ...]] = {1: (1.0,), 2: (0.6, 0.4), 3: (0.35, 0.35, 0.3)}

# Longest /w/ as a short /u/; the rest of its espeak duration goes to the next segment.
W_MAX_S = 0.060
# Shortest segment VocalTractLab handles cleanly.
MIN_SEGMENT_S = 0.020


class UnknownPhonemeError(ValueError):
    """An espeak phoneme name has no VocalTractLab equivalent."""

    def __init__(self, name: str, language: str, context: str):
        super().__init__(
            f"unknown phoneme {name!r} (code points {[hex(ord(c)) for c in name]}) "
            f"for language {language!r} in {context!r}: add it to tools/corpus/vtlcorpus/phonemes.py"
        )
        self.name = name


@dataclass(frozen=True)
class Segment:
    """One VocalTractLab segment: ``symbol`` None is a pause."""

    symbol: str | None
    duration_s: float
    source: str = ""


def _normalise(name: str) -> str:
    """Drop espeak's markers that carry no articulation: stress, the '-' of French/cmn
    unstressed vowels is kept for table lookups first, so this is only the fallback."""
    name = unicodedata.normalize("NFC", name)
    return name.replace("ˈ", "").replace("ˌ", "")


def table_for(language: str) -> dict[str, tuple[str, ...]]:
    """The merged IPA -> VTL table of one language."""
    if language not in LANGUAGE:
        raise ValueError(f"unsupported language {language!r}; known: {sorted(LANGUAGE)}")
    table = dict(COMMON)
    table.update(LANGUAGE[language])
    return table


def map_name(name: str, language: str, context: str = "") -> tuple[str, ...]:
    """Map one espeak phoneme name to VTL symbols, splitting unknown strings greedily.

    Raises ``UnknownPhonemeError`` when any part of the name cannot be mapped.
    """
    table = table_for(language)
    name = _normalise(name)
    if name in table:
        return table[name]
    stripped = name.replace("-", "")
    if stripped in table:
        return table[stripped]
    out: list[str] = []
    i = 0
    while i < len(stripped):
        for j in range(len(stripped), i, -1):
            part = stripped[i:j]
            if part in table:
                out.extend(table[part])
                i = j
                break
        else:
            raise UnknownPhonemeError(name, language, context)
    if not out:
        raise UnknownPhonemeError(name, language, context)
    return tuple(out)


def to_segments(events: list[tuple[str, float]], language: str, context: str = "") -> list[Segment]:
    """Timed espeak phonemes ``(name, duration_s)`` (empty name = pause) -> VTL segments.

    Pauses stay pauses; every other name is validated and split. /w/ is capped at ``W_MAX_S``
    with the rest carried to the next segment; segments shorter than ``MIN_SEGMENT_S`` are
    lengthened at the expense of their neighbour so the total duration is unchanged.
    """
    out: list[Segment] = []
    carry = 0.0
    for name, dur in events:
        dur += carry
        carry = 0.0
        if name == "":
            out.append(Segment(None, dur, ""))
            continue
        symbols = map_name(name, language, context)
        for s in symbols:
            if s not in VTL_SYMBOLS:
                raise UnknownPhonemeError(f"{name}->{s}", language, context)
        if _normalise(name) == "w" and dur > W_MAX_S:
            carry = dur - W_MAX_S
            dur = W_MAX_S
        weights = SPLIT_WEIGHTS[len(symbols)] if len(symbols) in SPLIT_WEIGHTS else (
            (1.0 / len(symbols),) * len(symbols)
        )
        for s, w in zip(symbols, weights):
            out.append(Segment(s, dur * w, name))
    if carry > 0 and out:
        last = out[-1]
        out[-1] = Segment(last.symbol, last.duration_s + carry, last.source)
    return _enforce_min_duration(out)


def _enforce_min_duration(segs: list[Segment]) -> list[Segment]:
    segs = list(segs)
    for i, s in enumerate(segs):
        if s.symbol is None or s.duration_s >= MIN_SEGMENT_S:
            continue
        need = MIN_SEGMENT_S - s.duration_s
        # Borrow from the longer neighbour.
        cands = [j for j in (i - 1, i + 1) if 0 <= j < len(segs)]
        if not cands:
            continue
        j = max(cands, key=lambda k: segs[k].duration_s)
        if segs[j].duration_s - need >= MIN_SEGMENT_S:
            segs[j] = Segment(segs[j].symbol, segs[j].duration_s - need, segs[j].source)
            segs[i] = Segment(s.symbol, MIN_SEGMENT_S, s.source)
    return segs
