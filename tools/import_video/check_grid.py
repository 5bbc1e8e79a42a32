"""Check the video importer against the GRID data's own tracks (run by hand; MediaPipe is heavy).

Usage: tools/import_video/check_grid.sh [--src ../shared/data/grid_s1] [--out corpora/grid_s1_video]

1. Imports every video in <src>/video/ with import_video (25 fps MPEG-1) and compares each clip
   with the provided track of the same clip, mapped by the same MediaPipe -> iBUG table:
   frame count, found flags, landmark error (mean Euclidean distance over the 27 shape points,
   in eye-corner distances), lip height difference, raw vertex difference in pixels, audio.
2. Resampling: re-encodes two videos losslessly at 50 fps and 30 fps and checks that their
   imports agree with the 25 fps import (50 fps holds every 25 fps frame twice, so it must agree
   as closely as the tracker repeats itself; 30 fps frames sit between the 25 fps ones, so
   agreement is limited by how far the mouth moves in 1/75 s).
Exit status 0 when every threshold holds.
"""

import argparse
import csv
import glob
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.dirname(HERE)
REPO = os.path.dirname(TOOLS)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(TOOLS, "import_grid"))
sys.path.insert(0, os.path.join(TOOLS, "sync_check"))

import import_video  # noqa: E402
from import_grid import read_track  # noqa: E402
from mp_to_ibug import SHAPE_POINT_IDS, convert_track  # noqa: E402
from wavio import read_wav_mono  # noqa: E402

# Pass/fail thresholds, in eye-corner distances (iod) unless stated. The tracker's own
# frame-to-frame jitter on still frames is about 0.005 iod; the same tracker on the same decoded
# frames should reproduce the provided tracks far more closely than that.
MAX_MEAN_LANDMARK_ERROR = 0.005
MAX_LIP_HEIGHT_ERROR = 0.01
MAX_AUDIO_LENGTH_DIFF_S = 0.04
RESAMPLE_50_MAX_MEAN_ERROR = 0.01
RESAMPLE_30_MAX_MEAN_ERROR = 0.03


def read_clip_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    xy = np.array([[float(r[f"{a}{p}"]) for p in SHAPE_POINT_IDS for a in "xy"] for r in rows])
    found = np.array([r.get("found", "1") == "1" for r in rows])
    return xy.reshape(len(rows), -1, 2), found


def shape_errors(a, b):
    """Per-frame mean point distance and lip-height difference between two (n, 27, 2) tracks."""
    dist = np.linalg.norm(a - b, axis=2).mean(axis=1)
    i62, i66 = SHAPE_POINT_IDS.index(62), SHAPE_POINT_IDS.index(66)
    height = lambda t: t[:, i66, 1] - t[:, i62, 1]  # noqa: E731
    return dist, np.abs(height(a) - height(b))


def provided_shapes(track_csv):
    vertices, found = read_track(track_csv)
    columns, _ = convert_track(vertices, found)
    col = dict(columns)
    xy = np.stack([np.stack([col[f"x{p}"], col[f"y{p}"]], axis=1) for p in SHAPE_POINT_IDS], axis=1)
    return xy, found, vertices


def run_import(videos, out, src, extra=()):
    args = [*videos, "--out", out, "--id-prefix", "s1_", "--speaker", "s1",
            "--align-dir", os.path.join(src, "clips"), "--keep-tracks", *extra]
    code = import_video.main(args)
    if code != 0:
        raise SystemExit(f"import_video failed with status {code}")


def compare_with_provided(src, out, videos):
    print("\n== video import vs the provided GRID tracks ==")
    print(f"{'clip':<11} {'frames':>7} {'found':>6} {'lmk mean':>9} {'lmk max':>8} "
          f"{'lip mean':>9} {'lip max':>8} {'raw px max':>10} {'audio s':>8}")
    failures = []
    worst = {"lmk_mean": 0.0, "lmk_max": 0.0, "lip_max": 0.0}
    for video in videos:
        clip = "s1_" + os.path.splitext(os.path.basename(video))[0]
        ref_xy, ref_found, ref_vertices = provided_shapes(os.path.join(src, "clips", clip + ".csv"))
        xy, found = read_clip_csv(os.path.join(out, clip + ".csv"))
        if len(xy) != len(ref_xy):
            failures.append(f"{clip}: {len(xy)} frames, provided track has {len(ref_xy)}")
            continue
        dist, lip = shape_errors(xy, ref_xy)
        raw_vertices, _ = read_track(os.path.join(out, "report", "tracks", clip + ".mp.csv"))
        raw_px = max(float(np.nanmax(np.abs(raw_vertices[v] - ref_vertices[v])))
                     for v in ref_vertices)
        ours, rate = read_wav_mono(os.path.join(out, clip + ".wav"))
        ref, ref_rate = read_wav_mono(os.path.join(src, "clips", clip + ".wav"))
        audio_diff = abs(len(ours) / rate - len(ref) / ref_rate)
        found_agree = int((found == ref_found).sum())
        print(f"{clip:<11} {len(xy):>7} {found_agree:>3}/{len(xy):<2} {dist.mean():>9.5f} "
              f"{dist.max():>8.5f} {lip.mean():>9.5f} {lip.max():>8.5f} {raw_px:>10.3f} "
              f"{audio_diff:>8.3f}")
        worst["lmk_mean"] = max(worst["lmk_mean"], dist.mean())
        worst["lmk_max"] = max(worst["lmk_max"], dist.max())
        worst["lip_max"] = max(worst["lip_max"], lip.max())
        if dist.mean() > MAX_MEAN_LANDMARK_ERROR:
            failures.append(f"{clip}: mean landmark error {dist.mean():.4f} > {MAX_MEAN_LANDMARK_ERROR}")
        if lip.max() > MAX_LIP_HEIGHT_ERROR:
            failures.append(f"{clip}: lip height differs by {lip.max():.4f} > {MAX_LIP_HEIGHT_ERROR}")
        if audio_diff > MAX_AUDIO_LENGTH_DIFF_S:
            failures.append(f"{clip}: audio length differs by {audio_diff:.3f} s")
        if found_agree != len(xy):
            failures.append(f"{clip}: found flags differ on {len(xy) - found_agree} frames")
    print(f"worst: mean landmark error {worst['lmk_mean']:.5f} (limit {MAX_MEAN_LANDMARK_ERROR}), "
          f"max landmark error {worst['lmk_max']:.5f}, max lip height error {worst['lip_max']:.5f} "
          f"(limit {MAX_LIP_HEIGHT_ERROR}) iod")
    return failures


def reencode(video, fps, out_path):
    cmd = ["ffmpeg", "-nostdin", "-loglevel", "error", "-y", "-i", video, "-vf", f"fps={fps}",
           "-c:v", "ffv1", "-c:a", "pcm_s16le", out_path]
    subprocess.run(cmd, check=True)


def compare_resampled(src, out, videos):
    print("\n== resampling to 25 fps: 50 fps and 30 fps re-encodes vs the 25 fps import ==")
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        for fps, limit in ((50, RESAMPLE_50_MAX_MEAN_ERROR), (30, RESAMPLE_30_MAX_MEAN_ERROR)):
            copies = []
            for video in videos:
                stem = os.path.splitext(os.path.basename(video))[0]
                path = os.path.join(tmp, f"{stem}.mkv")
                reencode(video, fps, path)
                copies.append(path)
            out_fps = os.path.join(tmp, f"corpus{fps}")
            run_import(copies, out_fps, src, ["--no-sync-check"])
            for video in videos:
                clip = "s1_" + os.path.splitext(os.path.basename(video))[0]
                xy, _ = read_clip_csv(os.path.join(out_fps, clip + ".csv"))
                ref, _ = read_clip_csv(os.path.join(out, clip + ".csv"))
                n = min(len(xy), len(ref))
                dist, lip = shape_errors(xy[:n], ref[:n])
                print(f"{clip} at {fps} fps: {len(xy)} face frames (25 fps import: {len(ref)}), "
                      f"landmark error mean {dist.mean():.5f} max {dist.max():.5f}, "
                      f"lip height error mean {lip.mean():.5f} max {lip.max():.5f} iod")
                if abs(len(xy) - len(ref)) > 1:
                    failures.append(f"{clip} at {fps} fps: {len(xy)} frames vs {len(ref)}")
                if dist.mean() > limit:
                    failures.append(f"{clip} at {fps} fps: mean error {dist.mean():.4f} > {limit}")
    return failures


def main(argv=None):
    shared = os.environ.get("LIPSYNC_SHARED_DATA") or os.path.join(REPO, "..", "shared", "data")
    ap = argparse.ArgumentParser(description="Compare the video importer with the GRID tracks.")
    ap.add_argument("--src", default=os.path.join(shared, "grid_s1"))
    ap.add_argument("--out", default=os.path.join(REPO, "corpora", "grid_s1_video"))
    args = ap.parse_args(argv)
    videos = sorted(glob.glob(os.path.join(args.src, "video", "*.mpg")))
    if not videos:
        print(f"check_grid: no videos in {args.src}/video", file=sys.stderr)
        return 2
    # The sync predictor is cross-fitted on these clips, independent of the GRID import.
    run_import(videos, args.out, args.src)
    failures = compare_with_provided(args.src, args.out, videos)
    failures += compare_resampled(args.src, args.out, videos[:2])
    print()
    if failures:
        print(f"FAIL: {len(failures)} problem(s)")
        for f in failures:
            print(f"  {f}")
        return 1
    print(f"PASS: {len(videos)} videos agree with the provided tracks; resampling agrees")
    return 0


if __name__ == "__main__":
    sys.exit(main())
