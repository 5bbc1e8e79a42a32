import numpy as np
import pytest

vtl = pytest.importorskip("vocaltractlab_cython")

from vtlcorpus import face  # noqa: E402


@pytest.fixture(scope="module")
def mapper():
    neutral = np.array([i["standard"] for i in vtl.get_param_info("tract")], dtype=float)
    return face.FaceMapper(vtl, vtl.speaker_path(), neutral, 9.0), neutral


def _state(neutral, **kw):
    t = neutral.copy()
    for k, v in kw.items():
        t["HX HY JX JA LP LD".split().index(k)] = v
    return t


def test_open_mouth_points_are_ordered_like_ibug(mapper):
    m, neutral = mapper
    p = m.points(_state(neutral, JA=-4.0, LD=1.2))
    assert p[48][0] < p[51][0] < p[54][0]
    assert p[51][1] < p[62][1] < p[66][1] < p[57][1]  # y down: top lip above bottom lip
    assert 0.05 < p[66][1] - p[62][1] < 0.25
    assert 0.25 < p[54][0] - p[48][0] < 0.5
    assert p[8][1] > p[57][1]  # chin below the lower lip


def test_closed_lips_have_no_negative_opening_and_jaw_drop_moves_chin(mapper):
    m, neutral = mapper
    closed = m.points(_state(neutral, JA=-1.0, LD=-0.3))
    assert closed[66][1] - closed[62][1] == pytest.approx(0.0, abs=1e-6)
    open_jaw = m.points(_state(neutral, JA=-6.0, LD=-0.3))
    assert open_jaw[8][1] - closed[8][1] > 0.02
    assert open_jaw[30] == closed[30]  # the nose is fixed in the face frame
