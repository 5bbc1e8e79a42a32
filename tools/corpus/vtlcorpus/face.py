"""Tract state -> iBUG-68 mouth, chin and nose points in a fixed face frame.

Face frame: origin at the midpoint of the outer eye corners, x to the viewer's right, y down,
unit = outer eye-corner distance (``iod_cm`` centimetres of the VocalTractLab face). The skull is
fixed; lips and jaw move. VocalTractLab's coordinates are cm with x forward, y up, z lateral;
the frontal view is (z, -y).

Lip meshes (surfaces 4 = upper lip, 5 = lower lip) have 9 ribs x 10 points: rib 0 is the lip
corner, rib 8 the midline; point 5 is the inner lip edge, point 9 the outer edge. VocalTractLab
has no skin, so the chin follows the lower incisor edge, a rigid rotation by the jaw angle JA
about the jaw fulcrum of the speaker file.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

UPPER_LIP, LOWER_LIP, LOWER_TEETH = 4, 5, 1
INNER, OUTER = 5, 9
JA, LD = 3, 5

MOUTH_IDS = list(range(48, 68))
JAW_IDS = list(range(5, 12))
NOSE_IDS = list(range(30, 36))

# Where the closed-lip line of the rest posture sits below the eye line, and the chin/jaw and
# nose layout at rest: means of the GRID speaker s1's MediaPipe tracks (iod units, symmetrised).
MOUTH_Y = 0.884
JAW_TEMPLATE = {5: (-0.527, 1.076), 6: (-0.430, 1.182), 7: (-0.252, 1.318), 8: (0.0, 1.378),
                9: (0.252, 1.318), 10: (0.430, 1.182), 11: (0.527, 1.076)}
# Share of the chin-tip movement seen at each jaw point: points nearer the jaw angle sit closer
# to the fulcrum and move less.
JAW_WEIGHT = {5: 0.55, 6: 0.75, 7: 0.92, 8: 1.0, 9: 0.92, 10: 0.75, 11: 0.55}
NOSE = {30: (0.0, 0.504), 31: (-0.13, 0.600), 32: (-0.065, 0.612), 33: (0.0, 0.618),
        34: (0.065, 0.612), 35: (0.13, 0.600)}

# The closed rest posture (blended in during silences, see tract.py).
REST = {"JX": 0.0, "JA": -1.0, "LP": -0.07, "LD": -0.1}


def jaw_fulcrum(speaker_path: str) -> tuple[float, float]:
    """(x, y) in cm of the jaw fulcrum in a speaker file."""
    jaw = ET.parse(speaker_path).getroot().find("vocal_tract_model/anatomy/jaw")
    if jaw is None:
        raise ValueError(f"{speaker_path}: no <jaw> element")
    return float(jaw.get("fulcrum_x")), float(jaw.get("fulcrum_y"))


def _interp_z(poly: np.ndarray, z: float) -> float:
    """y of a lip polyline (ribs ordered corner -> midline, z increasing) at lateral position z."""
    zs, ys = poly[:, 2], poly[:, 1]
    order = np.argsort(zs)
    return float(np.interp(z, zs[order], ys[order]))


class FaceMapper:
    """Maps tract states of one speaker to face points (iod units, screen convention)."""

    def __init__(self, vtl, speaker_path: str, rest_tract: np.ndarray, iod_cm: float):
        self.vtl = vtl
        self.iod = iod_cm
        self.fulcrum = jaw_fulcrum(speaker_path)
        teeth0 = vtl.get_surface_vertices(self._with_ja(rest_tract, 0.0), LOWER_TEETH)
        flat = teeth0.reshape(-1, 3)
        mid = flat[np.abs(flat[:, 2]) < 1e-6]
        pts = mid if len(mid) else flat
        self.incisor0 = pts[np.argmax(pts[:, 0] + pts[:, 1])][:2]  # front-top edge at JA = 0
        rest = rest_tract.copy()
        for k, v in REST.items():
            rest["HX HY JX JA LP LD".split().index(k)] = v
        up, lo = self._meshes(rest)
        contact = 0.5 * (up[8, INNER, 1] + lo[8, INNER, 1])
        self.y_offset = MOUTH_Y + contact / self.iod  # screen y = y_offset - y_cm / iod
        self.chin_rest = self._incisor_y(REST["JA"])

    @staticmethod
    def _with_ja(tract: np.ndarray, ja: float) -> np.ndarray:
        t = tract.copy()
        t[JA] = ja
        return t

    def _incisor_y(self, ja_deg: float) -> float:
        a = math.radians(ja_deg)
        fx, fy = self.fulcrum
        dx, dy = self.incisor0[0] - fx, self.incisor0[1] - fy
        return fy + dx * math.sin(a) + dy * math.cos(a)

    def _meshes(self, tract: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.vtl.get_surface_vertices(tract, UPPER_LIP), self.vtl.get_surface_vertices(tract, LOWER_LIP)

    def _xy(self, z_cm: float, y_cm: float) -> tuple[float, float]:
        return z_cm / self.iod, self.y_offset - y_cm / self.iod

    def points(self, tract: np.ndarray) -> dict[int, tuple[float, float]]:
        """iBUG id -> (x, y) for one tract state."""
        up, lo = self._meshes(tract)
        w = -float(up[0, OUTER, 2])  # half mouth width (corner z is negative)
        p: dict[int, tuple[float, float]] = {}
        uo, lo_o, ui, li = up[:, OUTER], lo[:, OUTER], up[:, INNER], lo[:, INNER]
        corner_y = 0.5 * (float(up[0, OUTER, 1]) + float(lo[0, OUTER, 1]))

        def outer(z, poly):
            return _interp_z(poly, -abs(z))

        p[48] = self._xy(-w, corner_y)
        p[54] = self._xy(w, corner_y)
        for pid, z in ((49, -2 * w / 3), (50, -w / 3), (51, 0.0), (52, w / 3), (53, 2 * w / 3)):
            p[pid] = self._xy(z, outer(z, uo))
        for pid, z in ((55, 2 * w / 3), (56, w / 3), (57, 0.0), (58, -w / 3), (59, -2 * w / 3)):
            p[pid] = self._xy(z, outer(z, lo_o))
        # Inner contour: where the lips press into each other (negative gap) both edges sit on
        # the contact line, so the inner opening is never negative.
        p[60] = self._xy(-w, corner_y)
        p[64] = self._xy(w, corner_y)
        for (pu, pl), z in (((61, 67), -w / 2), ((62, 66), 0.0), ((63, 65), w / 2)):
            yu, yl = outer(z, ui), outer(z, li)
            if yl > yu:
                yu = yl = 0.5 * (yu + yl)
            p[pu] = self._xy(z, yu)
            p[pl] = self._xy(z, yl)
        chin_dy = (self.chin_rest - self._incisor_y(float(tract[JA]))) / self.iod
        for pid, (x, y) in JAW_TEMPLATE.items():
            p[pid] = (x, y + JAW_WEIGHT[pid] * chin_dy)
        for pid, xy in NOSE.items():
            p[pid] = xy
        return p


CSV_IDS = MOUTH_IDS + JAW_IDS + NOSE_IDS


def csv_header() -> list[str]:
    """Clip CSV columns: frame, mouth 48-67, jaw 5-11, found, nose 30-35."""
    cols = ["frame"]
    for i in MOUTH_IDS + JAW_IDS:
        cols += [f"x{i}", f"y{i}"]
    cols.append("found")
    for i in NOSE_IDS:
        cols += [f"x{i}", f"y{i}"]
    return cols


def csv_row(frame: int, p: dict[int, tuple[float, float]]) -> list[str]:
    row = [str(frame)]
    for i in MOUTH_IDS + JAW_IDS:
        row += [f"{p[i][0]:.5f}", f"{p[i][1]:.5f}"]
    row.append("1")
    for i in NOSE_IDS:
        row += [f"{p[i][0]:.5f}", f"{p[i][1]:.5f}"]
    return row
