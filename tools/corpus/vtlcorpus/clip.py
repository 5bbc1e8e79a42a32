"""One clip end to end: text -> espeak -> VocalTractLab -> wav + face CSV + meta JSON.

Runs inside a worker process (VocalTractLab is a process-global singleton). Files are written
under temporary names and renamed; the meta JSON, written last, marks the clip as done and holds
the hashes a resumed run verifies.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.io import wavfile

from . import anatomy, espeak, face, phonemes, sync, tract

FRAME_SAMPLES = 1764  # 40 ms at 44.1 kHz
# Bump whenever a change to the generator changes its output: clips made by another version are
# made again on resume. (Meta files without the field come from version 1.)
GENERATOR_VERSION = 2
ESPEAK_WPM = 175
TARGET_RMS_DBFS = -20.0


@dataclass(frozen=True)
class ClipSpec:
    """Everything that determines one clip (drawn by plan.py from the seed)."""

    id: str
    split: str
    language: str
    text: str  # as written in index.csv
    synth_text: str  # what espeak reads (pinyin for Mandarin)
    speaker: str
    tract: str
    f0_median: float
    pitch_range: float
    rate: float
    effort: float
    gain_db: float
    lead_s: float
    tail_s: float


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def meta_path(out: Path, clip_id: str) -> Path:
    return out / "meta" / f"{clip_id}.json"


def is_done(out: Path, spec: ClipSpec) -> bool:
    """True when the clip's meta exists, matches the spec, and the file hashes verify."""
    mp = meta_path(out, spec.id)
    if not mp.exists():
        return False
    try:
        meta = json.loads(mp.read_text())
        if meta["spec"] != asdict(spec) or meta.get("generator_version", 1) != GENERATOR_VERSION:
            return False
        return all(sha256(out / name) == digest for name, digest in meta["sha256"].items())
    except (OSError, ValueError, KeyError):
        return False


class Worker:
    """Per-process state: the loaded speaker and its face mapper."""

    def __init__(self, out: Path, iod_cm: float):
        import vocaltractlab_cython as vtl

        self.vtl = vtl
        self.out = out
        self.iod_cm = iod_cm
        self.loaded: str | None = None
        self.mapper: face.FaceMapper | None = None

    def _load(self, tract_name: str) -> None:
        if self.loaded == tract_name:
            return
        import vocaltractlab_cython.VocalTractLabApi as api

        path = str(anatomy.speaker_file(self.out, tract_name))
        api._close()
        api._initialize(path)
        self.loaded = tract_name
        neutral = np.array([i["standard"] for i in self.vtl.get_param_info("tract")], dtype=float)
        self.mapper = face.FaceMapper(self.vtl, path, neutral, self.iod_cm)

    def make(self, spec: ClipSpec) -> dict:
        t0 = time.process_time()
        self._load(spec.tract)
        utt = espeak.speak_fresh(spec.synth_text, spec.language, int(round(ESPEAK_WPM * spec.rate)))
        segs = phonemes.to_segments(utt.phonemes, spec.language, context=f"{spec.id}: {spec.text}")
        speech_s = sum(s.duration_s for s in segs)
        total_s = spec.lead_s + speech_s + spec.tail_s
        n_frames = int(np.ceil(total_s * tract.SAMPLE_RATE / FRAME_SAMPLES))
        total_s = n_frames * FRAME_SAMPLES / tract.SAMPLE_RATE
        phrases = tract.split_phrases(segs, spec.lead_s)
        with tempfile.TemporaryDirectory(prefix="vtl-") as work:
            glottis, tr = tract.clip_states(self.vtl, phrases, total_s, Path(work))
        t_score = time.process_time()
        glottis[:, 0] = self._f0(utt, spec, len(glottis))
        glottis[:, tract.PR] *= spec.effort
        tr = tract.rest_in_silence(glottis, tr)
        if not np.all(np.isfinite(glottis)) or not np.all(np.isfinite(tr)):
            raise ValueError(f"{spec.id}: non-finite tract or glottis parameters")
        audio = np.asarray(self.vtl.synth_block(tr, glottis), dtype=np.float64)
        if not np.all(np.isfinite(audio)):
            raise ValueError(f"{spec.id}: VocalTractLab returned non-finite audio")
        t_synth = time.process_time()
        n_samples = n_frames * FRAME_SAMPLES
        audio = np.pad(audio, (0, max(0, n_samples - len(audio))))[:n_samples]
        pcm = self._level(audio, spec.gain_db)
        rows = []
        for k in range(n_frames):
            j0 = int(np.ceil(k * FRAME_SAMPLES / tract.SAMPLES_PER_STATE))
            j1 = int(np.floor(((k + 1) * FRAME_SAMPLES - 1) / tract.SAMPLES_PER_STATE))
            state = tr[j0 : j1 + 1].mean(axis=0)
            rows.append(face.csv_row(k, self.mapper.points(state)))
        t_geom = time.process_time()
        return self._write(spec, pcm, rows, segs, phrases, {
            "espeak_and_score": t_score - t0, "synthesis": t_synth - t_score, "geometry": t_geom - t_synth,
        }, n_frames)

    def _f0(self, utt: espeak.Utterance, spec: ClipSpec, n_states: int) -> np.ndarray:
        times, f0 = espeak.track_f0(utt.audio, utt.sample_rate)
        contour = espeak.fill_contour(times, f0)
        ref = float(np.nanmedian(f0[f0 > 0]))
        t_states = np.arange(n_states) / tract.STATE_RATE
        tau = t_states - spec.lead_s + utt.start_s
        logf = np.interp(tau, times, np.log(contour))
        out = spec.f0_median * np.exp(spec.pitch_range * (logf - np.log(ref)))
        return np.clip(out, 50.0, 500.0)

    @staticmethod
    def _level(audio: np.ndarray, gain_db: float) -> np.ndarray:
        frames = audio[: len(audio) // 441 * 441].reshape(-1, 441)
        rms = np.sqrt(np.mean(frames**2, axis=1))
        loud = rms[rms > 0.1 * rms.max()] if rms.max() > 0 else rms
        level = float(np.sqrt(np.mean(loud**2))) if loud.size else 1.0
        scale = 10 ** ((TARGET_RMS_DBFS + gain_db) / 20) / max(level, 1e-9)
        peak = np.abs(audio).max() * scale
        if peak > 0.97:
            scale *= 0.97 / peak
        return np.round(audio * scale * 32767).astype(np.int16)

    def _write(self, spec, pcm, rows, segs, phrases, cpu, n_frames) -> dict:
        out = self.out
        wav_p, csv_p = out / f"{spec.id}.wav", out / f"{spec.id}.csv"
        tmp_w, tmp_c = wav_p.with_suffix(".wav.tmp"), csv_p.with_suffix(".csv.tmp")
        wavfile.write(tmp_w, tract.SAMPLE_RATE, pcm)
        with open(tmp_c, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(face.csv_header())
            w.writerows(rows)
        os.replace(tmp_w, wav_p)
        os.replace(tmp_c, csv_p)
        res = sync.check(wav_p, csv_p)
        trk = sync.read_track(csv_p)
        height = trk["y66"] - trk["y62"]
        width = trk["x54"] - trk["x48"]
        t = spec.lead_s
        seg_times = []
        for s in segs:
            seg_times.append([s.symbol or "", round(t, 4), round(s.duration_s, 4), s.source])
            t += s.duration_s
        meta = {
            "generator_version": GENERATOR_VERSION,
            "spec": asdict(spec),
            "seconds": n_frames * FRAME_SAMPLES / tract.SAMPLE_RATE,
            "frames": n_frames,
            "phrases": len(phrases),
            "segments": seg_times,
            "cpu_s": {k: round(v, 3) for k, v in cpu.items()},
            "sync": {"lag_frames": res.lag_frames, "lag_ms": round(res.lag_ms, 1), "peak_corr": round(res.peak_corr, 4),
                     "corr_by_lag_ms": {str(k): round(v, 4) for k, v in res.corr_by_lag_ms.items()}},
            "lip_height": [float(height.min()), float(np.median(height)), float(height.max())],
            "lip_width": [float(width.min()), float(np.median(width)), float(width.max())],
            "sha256": {wav_p.name: sha256(wav_p), csv_p.name: sha256(csv_p)},
        }
        mp = meta_path(out, spec.id)
        mp.parent.mkdir(parents=True, exist_ok=True)
        tmp = mp.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(meta, indent=1, ensure_ascii=False))
        os.replace(tmp, mp)
        return meta
