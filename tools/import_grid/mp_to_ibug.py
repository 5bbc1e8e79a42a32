"""MediaPipe FaceMesh vertices -> corpus face shapes (iBUG-68 numbering, eye-corner units).

The correspondence (documented with its reasons in docs/corpus-format.md):
- lips: iBUG places 48/54 at the outer corners, 51/57 at the midline, 50/52 at the peaks of
  the Cupid's bow, 49/53 and 55/56/58/59 a third of the way along each half-lip, and the inner
  points 61/63/65/67 half way between inner corner and midline. The MediaPipe vertices chosen
  are the ones closest to those arc-length positions along the MediaPipe lip contours
  (measured on GRID s1).
- jaw: iBUG spreads its 17 jaw points evenly along the jaw line, point 4 at about the height of
  the mouth corners and 8 at the chin tip; 5, 6, 7 are the MediaPipe jaw vertices nearest to
  3/4, 1/2 and 1/4 of the way along the contour from that height down to the chin (152).
"""

import numpy as np

# iBUG point -> MediaPipe FaceMesh vertex.
IBUG_FROM_MEDIAPIPE = {
    48: 61, 49: 40, 50: 37, 51: 0, 52: 267, 53: 270,
    54: 291, 55: 321, 56: 314, 57: 17, 58: 84, 59: 91,
    60: 78, 61: 81, 62: 13, 63: 311, 64: 308, 65: 402, 66: 14, 67: 178,
    5: 136, 6: 150, 7: 176, 8: 152, 9: 400, 10: 379, 11: 365,
}
# The points a FaceShape holds, in its storage order.
SHAPE_POINT_IDS = list(range(48, 68)) + list(range(5, 12))
# Nose tip (iBUG 30) and the lower nose line (iBUG 31-35, only when all 468 vertices are known).
NOSE_TIP = {30: 1}
NOSE_BASE = {31: 98, 32: 97, 33: 2, 34: 326, 35: 327}
# Outer eye corners: iBUG 36 = MediaPipe 33, iBUG 45 = MediaPipe 263. Their distance is the unit.
EYE_CORNERS = (33, 263)

COORD_FORMAT = "{:.5f}"


class NoFaceError(Exception):
    """No frame of the clip has a face, so nothing can be filled in."""


def _fill_gaps(values, found):
    """Linear interpolation over frames without a face; the ends hold the nearest value."""
    frames = np.arange(values.shape[0])
    out = values.copy()
    for col in range(values.shape[1]):
        out[:, col] = np.interp(frames, frames[found], values[found, col])
    return out


def longest_run(mask):
    """Length of the longest run of True in a boolean array."""
    best = run = 0
    for m in mask:
        run = run + 1 if m else 0
        best = max(best, run)
    return best


def convert_track(vertices, found):
    """Maps one clip's MediaPipe track to corpus columns.

    vertices: dict MediaPipe vertex -> float array (n_frames, 2) of pixel (x, y); rows of frames
    without a face may hold anything. found: bool array (n_frames,).
    Returns (columns, stats): columns is an ordered list of (name, array) to write after `frame`;
    coordinates are divided by the clip's median eye-corner distance, origin untouched.
    """
    found = np.asarray(found, dtype=bool)
    if not found.any():
        raise NoFaceError("no frame has a face")
    left, right = (np.asarray(vertices[v], dtype=np.float64) for v in EYE_CORNERS)
    iod = np.hypot(*(right - left).T)
    # One scale per clip: dividing each frame by its own eye distance would turn the ~0.5 %
    # frame-to-frame jitter of that distance into motion of every point (origin is far away).
    scale = float(np.median(iod[found]))
    if not scale > 0:
        raise NoFaceError("the eye-corner distance is zero")

    wanted = dict(IBUG_FROM_MEDIAPIPE)
    wanted.update(NOSE_TIP)
    if all(v in vertices for v in NOSE_BASE.values()):
        wanted.update(NOSE_BASE)
    ids = SHAPE_POINT_IDS + sorted(i for i in wanted if i not in SHAPE_POINT_IDS)
    ids = [i for i in ids if wanted[i] in vertices]
    stacked = np.concatenate([np.asarray(vertices[wanted[i]], dtype=np.float64) for i in ids], axis=1)
    stacked = _fill_gaps(stacked, found) / scale

    columns = [("found", found.astype(int))]
    for n, point in enumerate(ids):
        columns.append((f"x{point}", stacked[:, 2 * n]))
        columns.append((f"y{point}", stacked[:, 2 * n + 1]))
    stats = {
        "iod_px": scale,
        "iod_rel_std": float(np.std(iod[found]) / scale),
        "found_frames": int(found.sum()),
        "frames": int(found.size),
        "max_lost_run": longest_run(~found),
    }
    return columns, stats


def lip_height(columns):
    """y66 - y62 per frame from converted columns."""
    col = dict(columns)
    return col["y66"] - col["y62"]


def write_clip_csv(path, columns):
    """Writes `frame` plus the columns, coordinates with five decimals."""
    names = [name for name, _ in columns]
    n = len(columns[0][1])
    with open(path, "w", newline="") as f:
        f.write("frame," + ",".join(names) + "\n")
        for k in range(n):
            cells = [str(k)]
            for name, values in columns:
                v = values[k]
                cells.append(str(int(v)) if name == "found" else COORD_FORMAT.format(v))
            f.write(",".join(cells) + "\n")
