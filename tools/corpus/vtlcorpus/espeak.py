"""espeak-ng through its C library: timed phoneme events (IPA names) and espeak's own audio.

``espeak-ng --pho`` needs mbrola, which is not installed here; the library's phoneme events give
the names and sample positions instead, so durations and intonation are espeak's own prosody.

espeak-ng's output depends on what the library synthesised before in the same process (its
waveform generator keeps running counters; the same text can come out 1000 samples longer), and
``espeak_Terminate`` + ``espeak_Initialize`` hangs. So ``speak_fresh`` runs every utterance in a
new process (``python -m vtlcorpus.espeak``): identical output whatever ran before.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from dataclasses import dataclass

import numpy as np

_AUDIO_OUTPUT_SYNCHRONOUS = 2
_INIT_PHONEME_EVENTS = 0x0001
_INIT_PHONEME_IPA = 0x0002
_EVENT_LIST_TERMINATED = 0
_EVENT_PHONEME = 7
_CHARS_UTF8 = 1
_PARAM_RATE = 1

# Zero-length phoneme events take this share of the previous phoneme (at most the maximum).
ZERO_LENGTH_SHARE, ZERO_LENGTH_MAX_S = 0.4, 0.08

# espeak voice per corpus language.
VOICES = {"en": "en-us", "de": "de", "fr": "fr", "cmn": "cmn-latn-pinyin"}


class EspeakError(RuntimeError):
    """espeak-ng could not be loaded or failed on a text."""


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_int),
        ("unique_identifier", ctypes.c_uint),
        ("text_position", ctypes.c_int),
        ("length", ctypes.c_int),
        ("audio_position", ctypes.c_int),
        ("sample", ctypes.c_int),
        ("user_data", ctypes.c_void_p),
        ("id", _EventId),
    ]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event))


@dataclass
class Utterance:
    """espeak's rendering of one text: phonemes with durations and the audio they came with."""

    phonemes: list[tuple[str, float]]  # (IPA name, duration s); "" = pause
    audio: np.ndarray  # float32 mono
    sample_rate: int
    start_s: float  # espeak audio time of the first phoneme


class Espeak:
    """One espeak-ng instance (the library is process-global: one per process)."""

    def __init__(self) -> None:
        path = ctypes.util.find_library("espeak-ng") or "libespeak-ng.so.1"
        try:
            self._lib = ctypes.CDLL(path)
        except OSError as e:
            raise EspeakError(f"cannot load libespeak-ng ({path}): install espeak-ng ({e})") from e
        rate = self._lib.espeak_Initialize(_AUDIO_OUTPUT_SYNCHRONOUS, 500, None, _INIT_PHONEME_EVENTS | _INIT_PHONEME_IPA)
        if rate <= 0:
            raise EspeakError("espeak_Initialize failed")
        self.sample_rate = int(rate)
        self._chunks: list[np.ndarray] = []
        self._events: list[tuple[int, str]] = []
        self._cb = _CALLBACK(self._on_synth)  # keep a reference: the C side holds the pointer
        self._lib.espeak_SetSynthCallback(self._cb)

    def version(self) -> str:
        """espeak-ng's version string."""
        f = self._lib.espeak_Info
        f.restype = ctypes.c_char_p
        v = f(None)
        return v.decode() if v else "unknown"

    def _on_synth(self, wav, n, events) -> int:
        if n > 0 and wav:
            self._chunks.append(np.ctypeslib.as_array(wav, shape=(n,)).astype(np.float32) / 32768.0)
        i = 0
        while events[i].type != _EVENT_LIST_TERMINATED:
            e = events[i]
            if e.type == _EVENT_PHONEME:
                name = bytes(e.id.string).split(b"\0")[0].decode("utf-8", errors="strict")
                self._events.append((int(e.sample), name))
            i += 1
        return 0

    def speak(self, text: str, language: str, words_per_minute: int) -> Utterance:
        """Synthesise ``text``; return timed phonemes and espeak's audio."""
        voice = VOICES.get(language)
        if voice is None:
            raise EspeakError(f"no espeak voice for language {language!r}")
        if self._lib.espeak_SetVoiceByName(voice.encode()) != 0:
            raise EspeakError(f"espeak voice {voice!r} not available")
        self._lib.espeak_SetParameter(_PARAM_RATE, int(words_per_minute), 0)
        self._chunks, self._events = [], []
        data = text.encode("utf-8")
        rc = self._lib.espeak_Synth(data, len(data) + 1, 0, 0, 0, _CHARS_UTF8, None, None)
        self._lib.espeak_Synchronize()
        if rc != 0:
            raise EspeakError(f"espeak_Synth returned {rc} for {text!r}")
        audio = np.concatenate(self._chunks) if self._chunks else np.zeros(0, np.float32)
        total = len(audio)
        phonemes: list[tuple[str, float]] = []
        events = sorted(self._events, key=lambda x: x[0])
        for k, (start, name) in enumerate(events):
            end = events[k + 1][0] if k + 1 < len(events) else total
            dur = (end - start) / self.sample_rate
            if dur > 0:
                phonemes.append((name, dur))
            elif name and phonemes and phonemes[-1][0]:
                # espeak reports an utterance-final /l/ with zero length: it is rendered inside
                # the vowel before it. Give it the end of that vowel instead of dropping it.
                prev_name, prev_dur = phonemes[-1]
                share = min(ZERO_LENGTH_SHARE * prev_dur, ZERO_LENGTH_MAX_S)
                phonemes[-1] = (prev_name, prev_dur - share)
                phonemes.append((name, share))
        if not any(n for n, _ in phonemes):
            raise EspeakError(f"espeak produced no phonemes for {text!r}")
        start = events[0][0] / self.sample_rate if events else 0.0
        return Utterance(phonemes, audio, self.sample_rate, start)


def speak_fresh(text: str, language: str, words_per_minute: int) -> Utterance:
    """``Espeak().speak`` in a fresh process, so the result depends only on the arguments."""
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory(prefix="espeak-") as tmp:
        out = Path(tmp) / "u.npz"
        args = json.dumps({"text": text, "language": language, "wpm": int(words_per_minute), "out": str(out)})
        res = subprocess.run([sys.executable, "-m", "vtlcorpus.espeak", args], cwd=Path(__file__).resolve().parent.parent,
                             capture_output=True, text=True)
        if res.returncode != 0 or not out.exists():
            raise EspeakError(f"espeak subprocess failed on {text!r}: {res.stderr.strip()[-1000:]}")
        z = np.load(out, allow_pickle=False)
        names = [str(n) for n in z["names"]]
        phonemes = list(zip(names, [float(d) for d in z["durations"]]))
        return Utterance(phonemes, z["audio"], int(z["sample_rate"]), float(z["start_s"]))


def track_f0(audio: np.ndarray, sample_rate: int, hop_s: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """F0 (Hz) every ``hop_s`` by normalised autocorrelation; unvoiced frames are NaN.

    Returns ``(times_s, f0)``. Good enough for espeak's clean, strictly periodic voice.
    """
    hop = int(round(hop_s * sample_rate))
    win = int(round(0.04 * sample_rate))
    lag_min, lag_max = int(sample_rate / 400), int(sample_rate / 55)
    n = max(0, (len(audio) - win) // hop + 1)
    times = (np.arange(n) * hop + win / 2) / sample_rate
    f0 = np.full(n, np.nan)
    if n == 0:
        return times, f0
    level = np.sqrt(np.mean(audio**2)) + 1e-9
    for i in range(n):
        x = audio[i * hop : i * hop + win].astype(np.float64)
        x = x - x.mean()
        e = np.dot(x, x)
        if e / win < (0.1 * level) ** 2:
            continue
        spec = np.fft.rfft(x, 2 * win)
        ac = np.fft.irfft(spec * np.conj(spec))[: lag_max + 2]
        seg = ac[lag_min : lag_max + 1] / e
        k = int(np.argmax(seg))
        if seg[k] < 0.45:
            continue
        lag = lag_min + k
        refined = float(lag)
        if 1 <= lag < len(ac) - 1:  # parabolic refinement
            a, b, c = ac[lag - 1], ac[lag], ac[lag + 1]
            d = a - 2 * b + c
            refined = lag + (0.5 * (a - c) / d if d != 0 else 0.0)
        # A peak on the edge of the search range can give a degenerate parabola whose vertex is at
        # a non-positive lag (seen on Mandarin): keep the integer lag then.
        f0[i] = sample_rate / (refined if refined > 0 else lag)
    return times, f0


def fill_contour(times: np.ndarray, f0: np.ndarray) -> np.ndarray:
    """Log-linear interpolation through unvoiced frames, then a 5-frame median to drop octave
    errors. Raises when nothing was voiced."""
    ok = np.isfinite(f0) & (f0 > 0)
    if ok.sum() < 3:
        raise EspeakError("pitch tracker found no voiced frames in espeak's audio")
    logf = np.interp(times, times[ok], np.log(f0[ok]))
    pad = np.pad(logf, 2, mode="edge")
    med = np.median(np.lib.stride_tricks.sliding_window_view(pad, 5), axis=1)
    return np.exp(med)


if __name__ == "__main__":
    import json
    import sys

    req = json.loads(sys.argv[1])
    try:
        utt = Espeak().speak(req["text"], req["language"], req["wpm"])
    except EspeakError as e:
        sys.stderr.write(f"{e}\n")
        sys.exit(1)
    np.savez(req["out"], names=np.array([n for n, _ in utt.phonemes], dtype=str),
             durations=np.array([d for _, d in utt.phonemes]), audio=utt.audio,
             sample_rate=utt.sample_rate, start_s=utt.start_s)
