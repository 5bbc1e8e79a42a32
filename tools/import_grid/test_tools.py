"""Unit tests of the importer helpers and the sync check, on synthetic data.

Run: tools/import_grid/.venv/bin/python -m unittest discover -s tools/import_grid -p 'test_*.py'
"""

import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(TOOLS, "sync_check"))
sys.path.insert(0, os.path.join(TOOLS, "import_video"))

import corpus_writer  # noqa: E402
import mp_to_ibug  # noqa: E402
import sync_check  # noqa: E402
from import_video import resample_to_face_rate  # noqa: E402
from wavio import read_wav_mono  # noqa: E402


def synthetic_vertices(n, iod_px=100.0, lip_open=None):
    """Every vertex the mapping needs, eye corners iod_px apart, inner lip opening lip_open."""
    needed = set(mp_to_ibug.IBUG_FROM_MEDIAPIPE.values()) | set(mp_to_ibug.EYE_CORNERS) | {1}
    vertices = {v: np.tile([200.0 + v * 0.01, 300.0], (n, 1)) for v in needed}
    vertices[33] = np.tile([150.0, 200.0], (n, 1))
    vertices[263] = np.tile([150.0 + iod_px, 200.0], (n, 1))
    if lip_open is not None:
        vertices[14] = vertices[13].copy()
        vertices[14][:, 1] += lip_open
    return vertices


class SplitRules(unittest.TestCase):
    def test_grid_rule_on_examples(self):
        self.assertEqual(corpus_writer.grid_split("s1_bbaf3s"), "test")  # f=5, 5+3 = 8
        self.assertEqual(corpus_writer.grid_split("s1_bbaf2n"), "train")
        self.assertEqual(corpus_writer.grid_split("bbah1n"), "test")  # h=7, 7+1 = 8
        self.assertEqual(corpus_writer.grid_split("bbah8n"), "train")  # 7+8 = 15
        self.assertEqual(corpus_writer.grid_split("s1_pbai8p"), "test")  # i=8, 8+8 = 16

    def test_grid_rule_holds_out_an_eighth_of_all_letter_digit_pairs(self):
        letters = "abcdefghijklmnopqrstuvxyz"  # GRID has no w
        digits = "123456789z"
        test = sum(corpus_writer.grid_split(f"bba{l}{d}n") == "test" for l in letters for d in digits)
        self.assertTrue(0.10 <= test / (len(letters) * len(digits)) <= 0.15, test)

    def test_non_grid_names_are_refused_by_the_grid_rule_and_hashed_by_auto(self):
        with self.assertRaises(ValueError):
            corpus_writer.grid_split("interview_01")
        self.assertEqual(corpus_writer.auto_split("interview_01"),
                         corpus_writer.hash_split("interview_01"))
        names = [f"clip{i}" for i in range(4000)]
        share = sum(corpus_writer.hash_split(n) == "test" for n in names) / len(names)
        self.assertAlmostEqual(share, 0.125, delta=0.02)

    def test_align_text_drops_silence(self):
        words = [(0, 1, "sil"), (1, 2, "bin"), (2, 3, "sp"), (3, 4, "blue"), (4, 5, "sil")]
        self.assertEqual(corpus_writer.align_text(words), "bin blue")


class Mapping(unittest.TestCase):
    def test_scale_is_the_median_eye_distance_and_origin_stays(self):
        n = 10
        v = synthetic_vertices(n, iod_px=100.0, lip_open=np.linspace(0, 20, n))
        v[263][3, 0] += 50.0  # one outlier frame must not change the scale
        columns, stats = mp_to_ibug.convert_track(v, np.ones(n, bool))
        col = dict(columns)
        self.assertAlmostEqual(stats["iod_px"], 100.0)
        np.testing.assert_allclose(col["y66"] - col["y62"], np.linspace(0, 0.2, n), atol=1e-12)
        self.assertAlmostEqual(col["x48"][0], v[61][0, 0] / 100.0)
        self.assertIn("x30", col)
        self.assertNotIn("x31", col)  # the lower nose line needs vertices the track lacks

    def test_lost_frames_are_interpolated_and_held_at_the_ends(self):
        n = 8
        v = synthetic_vertices(n, lip_open=np.arange(n, dtype=float) * 10.0)
        found = np.array([0, 1, 1, 0, 0, 1, 1, 0], bool)
        for k in np.flatnonzero(~found):
            for xy in v.values():
                xy[k] = np.nan
        columns, stats = mp_to_ibug.convert_track(v, found)
        col = dict(columns)
        np.testing.assert_allclose(col["y66"] - col["y62"], [0.1, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.6])
        np.testing.assert_array_equal(col["found"], found.astype(int))
        self.assertEqual(stats["max_lost_run"], 2)

    def test_a_clip_without_any_face_is_refused(self):
        with self.assertRaises(mp_to_ibug.NoFaceError):
            mp_to_ibug.convert_track(synthetic_vertices(4), np.zeros(4, bool))

    def test_written_track_has_the_required_columns(self):
        v = synthetic_vertices(3)
        columns, _ = mp_to_ibug.convert_track(v, np.ones(3, bool))
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "c.csv")
            mp_to_ibug.write_clip_csv(path, columns)
            with open(path) as f:
                header = f.readline().strip().split(",")
                rows = f.read().strip().split("\n")
        required = ["frame"] + [f"{a}{p}" for p in mp_to_ibug.SHAPE_POINT_IDS for a in "xy"]
        self.assertTrue(set(required) <= set(header))
        self.assertEqual([r.split(",")[0] for r in rows], ["0", "1", "2"])


class Resampling(unittest.TestCase):
    def test_30fps_motion_is_sampled_at_k_over_25(self):
        times = np.arange(90) / 30.0
        xy = np.stack([times * 100.0, np.zeros_like(times)], axis=1)
        found = np.ones(90, bool)
        found[40] = False
        t_out, found_out, out = resample_to_face_rate(times, found, {7: xy})
        self.assertEqual(len(t_out), 75)
        np.testing.assert_allclose(out[7][:, 0], np.arange(75) / 25.0 * 100.0, atol=1e-9)
        # 40/30 s lies between face frames 33 (1.32 s) and 34 (1.36 s): both used frame 40.
        self.assertEqual(list(np.flatnonzero(~found_out)), [33, 34])

    def test_25fps_is_passed_through(self):
        times = np.arange(75) / 25.0
        xy = np.random.default_rng(1).normal(size=(75, 2))
        _, found_out, out = resample_to_face_rate(times, np.ones(75, bool), {3: xy})
        np.testing.assert_allclose(out[3], xy, atol=1e-12)
        self.assertTrue(found_out.all())


def synthetic_clip(rng, lag, rate=16000, frames=75):
    """Noise bursts with a random envelope; the 'mouth' follows the envelope `lag` frames late."""
    envelope = np.clip(np.convolve(rng.random(frames + 10), np.ones(3) / 3, "same"), 0, None)
    envelope = envelope ** 3
    spf = rate // 25
    samples = rng.normal(size=frames * spf) * np.repeat(envelope[5:5 + frames], spf)
    opening = envelope[5 - lag:5 - lag + frames]
    return {"samples": samples, "rate": rate, "opening": opening}


class SyncCheck(unittest.TestCase):
    def test_shifted_clips_are_found_and_the_rest_are_in_sync(self):
        rng = np.random.default_rng(7)
        lags = [0] * 14 + [2, -2, 3, -3]
        clips = []
        for i, lag in enumerate(lags):
            clip = synthetic_clip(rng, lag)
            clip["id"] = f"c{i}"
            clips.append(clip)
        predictor, results = sync_check.check_clips(clips)
        self.assertEqual(predictor, "ridge")
        self.assertEqual([r["lag"] for r in results], lags)

    def test_a_saved_model_gives_the_same_lags(self):
        rng = np.random.default_rng(3)
        clips = [dict(synthetic_clip(rng, 0), id=f"c{i}") for i in range(12)]
        shifted = [dict(synthetic_clip(rng, 2), id="late"), dict(synthetic_clip(rng, -1), id="early")]
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "m.npz")
            sync_check.save_model(path, sync_check.fit_model(clips))
            predictor, results = sync_check.check_clips(shifted, sync_check.load_model(path))
        self.assertEqual(predictor, "ridge-model")
        self.assertEqual([r["lag"] for r in results], [2, -1])


class Wav(unittest.TestCase):
    def test_24bit_stereo_is_mixed_to_mono(self):
        import struct
        left = np.array([0.5, -0.25, 0.0])
        right = np.array([0.0, 0.25, -1.0])
        ints = np.stack([left, right], axis=1).reshape(-1) * (1 << 23)
        ints = np.clip(ints, -(1 << 23), (1 << 23) - 1).astype(np.int32)
        data = b"".join(int(v).to_bytes(3, "little", signed=True) for v in ints)
        fmt = struct.pack("<HHIIHH", 1, 2, 8000, 8000 * 6, 6, 24)
        wav = b"RIFF" + struct.pack("<I", 4 + 24 + 8 + len(data)) + b"WAVEfmt " + struct.pack("<I", 16) \
            + fmt + b"data" + struct.pack("<I", len(data)) + data
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "s.wav")
            with open(path, "wb") as f:
                f.write(wav)
            samples, rate = read_wav_mono(path)
        self.assertEqual(rate, 8000)
        np.testing.assert_allclose(samples, (left + right) / 2, atol=1e-6)


if __name__ == "__main__":
    unittest.main()
