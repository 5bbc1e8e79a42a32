import numpy as np
import pytest

from vtlcorpus import plan, tract
from vtlcorpus.phonemes import Segment


def test_plan_is_deterministic_and_test_set_is_held_out():
    a, b = plan.make_plan(7), plan.make_plan(7)
    assert plan.plan_hash(a) == plan.plan_hash(b)
    assert plan.plan_hash(a) != plan.plan_hash(plan.make_plan(8))
    train = [s for s in a if s.split == "train"]
    test = [s for s in a if s.split == "test"]
    assert not {s.text for s in train} & {s.text for s in test}
    assert not {s.speaker for s in train} & {s.speaker for s in test}
    assert len({s.tract for s in train}) >= 4
    assert {s.language for s in test} == {"en", "de", "fr", "cmn"}
    assert all(s.split == "test" for s in a if s.language != "en")
    assert len({s.id for s in a}) == len(a)


def test_plan_prefix_interleaves_speakers():
    first = [s for s in plan.make_plan(1)[:40] if s.split == "train"]
    assert len({s.tract for s in first}) == 4


def test_long_pauses_split_phrases_and_short_ones_merge():
    segs = [Segment("a", 0.1), Segment(None, 0.05), Segment("n", 0.1), Segment(None, 0.3), Segment("o", 0.2)]
    ph = tract.split_phrases(segs, 0.5)
    assert len(ph) == 2
    assert ph[0].start_s == pytest.approx(0.5)
    assert sum(s.duration_s for s in ph[0].segments) == pytest.approx(0.25)
    assert ph[1].start_s == pytest.approx(0.5 + 0.25 + 0.3)


def test_mouth_rests_closed_away_from_speech_only():
    n = 800
    g = np.zeros((n, 11))
    g[300:500, tract.PR] = 8000.0
    t = np.tile(np.linspace(0, 1, 19), (n, 1))
    t[:, 5] = 1.0  # lips 1 cm apart
    out = tract.rest_in_silence(g, t)
    ld = tract.TRACT_NAMES.index("LD")
    assert out[0, ld] == pytest.approx(-0.1) and out[-1, ld] == pytest.approx(-0.1)
    assert np.allclose(out[300:500], t[300:500])
    assert np.allclose(out[:, 8:], t[:, 8:])  # tongue untouched
