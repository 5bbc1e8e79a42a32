"""Reference test vectors for the Rust acoustic front end (src/features).

Writes into tests/fixtures/frontend/:
  reference_16k.wav   about 2.5 s of espeak-ng speech at 16 kHz, 16-bit, with -60 dB noise
  reference_16k.json  raw frames [log_energy, c1..c12] and regression deltas computed here

The features are computed with librosa (STFT, HTK mel filter bank, Savitzky-Golay deltas) and
scipy (orthonormal DCT-II), with exactly the parameters of FrontEndConfig::default():
25 ms Hamming window (as a function of time; at 16 kHz with frame centres on samples it is
numpy.hamming(401)), frame k centred at (10k + 5) ms, 512-point FFT, 26 HTK-mel
triangles from 0 to 8 kHz (no area normalisation), pre-emphasis 0.97 applied as the gain of the
16 kHz first-order filter at each bin, HTK lifter 22, power floor 1e-10, energy = mean square
below 8 kHz, deltas over 5 frames with the edge frames repeated.

For information only, the script also runs python_speech_features' classic mfcc (time-domain
pre-emphasis, filter edges rounded to FFT bins) on the same frames and prints how far it lies
from the reference; that number goes into docs/frontend.md, no test asserts it.

Run through tools/reference/generate.sh, which makes the virtual environment.
"""

import json
import pathlib
import shutil
import subprocess
import sys
import tempfile

import librosa
import numpy as np
import python_speech_features as psf
import scipy
import scipy.fft
import scipy.io.wavfile
import scipy.signal

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT_DIR = ROOT / "tests" / "fixtures" / "frontend"
SENTENCE = "Shall we see the sea? Yes, please."

RATE = 16000
FRAME_MS = 10.0
WINDOW_MS = 25.0
HALF_WIDTH = WINDOW_MS * RATE / 2000  # 200 samples
REACH = int(np.ceil(HALF_WIDTH))
BUFFER_LEN = 2 * REACH + 2  # every sample within half a window of a centre
FFT_LEN = 512  # next power of two
MEL_BANDS = 26
MEL_LOW_HZ = 0.0
MEL_HIGH_HZ = 8000.0
PRE_EMPHASIS = 0.97
PRE_EMPHASIS_REFERENCE_HZ = 16000.0
LIFTER = 22.0
POWER_FLOOR = 1e-10
DELTA_WIDTH = 5
NOISE_DB = -60.0


def speech_wav(path: pathlib.Path) -> None:
    """espeak-ng speech, resampled to 16 kHz, with low noise, as 16-bit PCM."""
    for tool in ("espeak-ng",):
        if shutil.which(tool) is None:
            sys.exit(f"{tool} is needed to make the reference speech (apt-get install espeak-ng)")
    with tempfile.TemporaryDirectory() as tmp:
        raw = pathlib.Path(tmp) / "speech.wav"
        subprocess.run(["espeak-ng", "-v", "en", "-s", "160", "-w", str(raw), SENTENCE], check=True)
        rate, pcm = scipy.io.wavfile.read(raw)
    assert rate == 22050, f"espeak-ng wrote {rate} Hz"
    x = pcm.astype(np.float64) / 32768.0
    x = scipy.signal.resample_poly(x, 320, 441)
    rng = np.random.default_rng(20261212)
    x = x + rng.normal(0.0, 10 ** (NOISE_DB / 20), size=x.shape)
    pcm16 = np.clip(np.round(x * 32768.0), -32768, 32767).astype(np.int16)
    scipy.io.wavfile.write(path, RATE, pcm16)


def frame_centres(num_samples: int) -> np.ndarray:
    """Exact centres in samples of the frames whose centre lies inside the input."""
    centres = []
    k = 0
    while True:
        c = (2 * k + 1) * FRAME_MS * RATE / 2000.0
        if c >= num_samples:
            return np.array(centres)
        centres.append(c)
        k += 1


def hamming_at(phase: float) -> np.ndarray:
    """The window as a function of time, sampled over a buffer starting REACH samples before
    sample floor(centre); the centre lies `phase` samples after that sample."""
    t = np.arange(BUFFER_LEN) - REACH - phase
    return np.where(np.abs(t) <= HALF_WIDTH, 0.54 + 0.46 * np.cos(np.pi * t / HALF_WIDTH), 0.0)


def reference_features(x: np.ndarray):
    centres = frame_centres(len(x))
    assert np.all(centres == np.floor(centres)), "at 16 kHz every centre falls on a sample"
    starts = centres.astype(int) - REACH
    hop = int(RATE * FRAME_MS / 1000)
    assert np.all(np.diff(starts) == hop), "16 kHz frames have an integer hop"
    pad_front = -int(starts[0])
    pad_back = int(starts[-1] + FFT_LEN - len(x)) + 1
    padded = np.concatenate([np.zeros(pad_front), x, np.zeros(max(pad_back, 0))])
    # The window occupies the first BUFFER_LEN of the FFT_LEN points, the rest is zero padding.
    window = np.zeros(FFT_LEN)
    window[:BUFFER_LEN] = hamming_at(0.0)
    assert np.allclose(window[: 2 * REACH + 1], np.hamming(2 * REACH + 1), atol=1e-12)
    stft = librosa.stft(
        padded, n_fft=FFT_LEN, hop_length=hop, win_length=FFT_LEN, window=window, center=False
    )[:, : len(centres)]
    window_power = np.sum(window**2)
    power = np.abs(stft) ** 2 / (FFT_LEN * window_power)

    freqs = np.arange(FFT_LEN // 2 + 1) * RATE / FFT_LEN
    high = min(MEL_HIGH_HZ, RATE / 2)
    sides = np.where(freqs > high, 0.0, np.where((freqs == 0) | (freqs == high), 1.0, 2.0))
    energy = np.log(np.maximum(sides @ power, POWER_FLOOR))

    w = 2 * np.pi * freqs / PRE_EMPHASIS_REFERENCE_HZ
    gain = 1 + PRE_EMPHASIS**2 - 2 * PRE_EMPHASIS * np.cos(w)
    mel = librosa.filters.mel(
        sr=RATE, n_fft=FFT_LEN, n_mels=MEL_BANDS, fmin=MEL_LOW_HZ, fmax=high, htk=True, norm=None
    )
    log_mel = np.log(np.maximum(mel @ (power * gain[:, None]), POWER_FLOOR))
    cep = scipy.fft.dct(log_mel, type=2, norm="ortho", axis=0)[1:13]
    n = np.arange(1, 13)
    cep *= (1 + LIFTER / 2 * np.sin(np.pi * n / LIFTER))[:, None]

    raw = np.vstack([energy[None, :], cep])  # 13 x frames
    delta = librosa.feature.delta(raw, width=DELTA_WIDTH, order=1, mode="nearest", axis=1)
    delta2 = librosa.feature.delta(raw, width=DELTA_WIDTH, order=2, mode="nearest", axis=1)
    return raw.T, delta.T, delta2.T, starts


def classic_psf_difference(x: np.ndarray, raw: np.ndarray, starts: np.ndarray) -> float:
    """Max |c1..c12| difference of python_speech_features' classic mfcc on the same frames."""
    pad_front = -int(starts[0])
    padded = np.concatenate([np.zeros(pad_front), x])
    feats = psf.mfcc(
        padded, samplerate=RATE, winlen=(2 * REACH + 1) / RATE, winstep=FRAME_MS / 1000, numcep=13,
        nfilt=MEL_BANDS, nfft=FFT_LEN, lowfreq=MEL_LOW_HZ, highfreq=MEL_HIGH_HZ,
        preemph=PRE_EMPHASIS, ceplifter=LIFTER, appendEnergy=False, winfunc=np.hamming,
    )
    n = min(len(feats), len(raw))
    voiced = raw[:n, 0] > np.log(10 ** (-40 / 10))
    return float(np.max(np.abs(feats[:n, 1:13] - raw[:n, 1:13])[voiced]))


def rounded(rows: np.ndarray):
    return [[float(f"{v:.7g}") for v in row] for row in rows]


def main() -> None:
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    wav = OUT_DIR / "reference_16k.wav"
    speech_wav(wav)
    rate, pcm = scipy.io.wavfile.read(wav)
    assert rate == RATE
    x = pcm.astype(np.float64) / 32768.0
    raw, delta, delta2, starts = reference_features(x)
    psf_diff = classic_psf_difference(x, raw, starts)
    fixture = {
        "generator": "tools/reference/make_frontend_reference.py",
        "versions": {
            "librosa": librosa.__version__,
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "sentence": SENTENCE,
        "sample_rate": RATE,
        "params": {
            "frame_ms": FRAME_MS, "window_ms": WINDOW_MS, "fft_len": FFT_LEN,
            "mel_bands": MEL_BANDS, "mel_low_hz": MEL_LOW_HZ, "mel_high_hz": MEL_HIGH_HZ,
            "pre_emphasis": PRE_EMPHASIS, "lifter": LIFTER, "power_floor": POWER_FLOOR,
            "delta_window": DELTA_WIDTH // 2,
        },
        "python_speech_features_classic_max_abs_diff_c1_c12_voiced": psf_diff,
        "frames": len(raw),
        "columns": "raw = [log_energy, c1..c12]; delta, delta2 = [E, c1..c6]",
        "raw": rounded(raw),
        "delta": rounded(delta[:, :7]),
        "delta2": rounded(delta2[:, :7]),
    }
    path = OUT_DIR / "reference_16k.json"
    path.write_text(json.dumps(fixture, separators=(",", ":")) + "\n")
    print(f"wrote {wav.relative_to(ROOT)} ({len(x) / RATE:.2f} s) and {path.relative_to(ROOT)} "
          f"({len(raw)} frames)")
    print(f"python_speech_features classic mfcc vs reference, voiced frames: "
          f"max |c1..c12| difference {psf_diff:.3f}")


if __name__ == "__main__":
    main()
