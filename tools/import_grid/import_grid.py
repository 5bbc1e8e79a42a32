"""Build a corpus from the GRID landmark tracks (MediaPipe FaceMesh vertices per video frame).

Usage: tools/import_grid/run.sh [--src ../shared/data/grid_s1] [--out corpora/grid_s1]
                                [--png docs/grid-clip.png [--png-clip s1_bbaf2n]]

Reads <src>/index.csv and <src>/clips/<id>.{csv,wav,align}; writes <out>/index.csv,
<out>/<id>.{wav,csv} and <out>/report/{sync.csv,excluded.csv,import.json,sync_model.npz}. Re-running rebuilds
the same corpus (stale clip files are removed). See docs/corpus-format.md.
"""

import argparse
import csv
import json
import os
import shutil
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(REPO, "tools", "sync_check"))

from corpus_writer import (align_text, grid_split, read_align, remove_stale_clips,  # noqa: E402
                           write_index)
from mp_to_ibug import NoFaceError, convert_track, lip_height, write_clip_csv  # noqa: E402
import sync_check  # noqa: E402
from wavio import read_wav_mono  # noqa: E402

FACE_FPS = 25
LANGUAGE = "en"


def default_src():
    shared = os.environ.get("LIPSYNC_SHARED_DATA") or os.path.join(REPO, "..", "shared", "data")
    return os.path.join(shared, "grid_s1")


def read_track(path):
    """Provided track CSV -> (vertices: dict vertex -> (n, 2) array, found: bool array)."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    col = {name: i for i, name in enumerate(header)}
    vertex_ids = sorted({int(h[2:-2]) for h in header if h.startswith("mp") and h.endswith("_x")})
    found = np.array([r[col["found"]] == "1" for r in rows], dtype=bool)
    vertices = {}
    for v in vertex_ids:
        xs, ys = col[f"mp{v}_x"], col[f"mp{v}_y"]
        vertices[v] = np.array(
            [[float(r[xs]), float(r[ys])] if r[xs] != "" else [np.nan, np.nan] for r in rows]
        )
    return vertices, found


def import_clip(src, clip_id):
    """Converts one clip; returns a dict, or raises with a reason."""
    clips_dir = os.path.join(src, "clips")
    vertices, found = read_track(os.path.join(clips_dir, clip_id + ".csv"))
    columns, stats = convert_track(vertices, found)
    wav = os.path.join(clips_dir, clip_id + ".wav")
    samples, rate = read_wav_mono(wav)
    seconds = len(samples) / rate
    frames = len(found)
    if abs(frames - seconds * FACE_FPS) > 1.0:
        raise ValueError(f"{frames} frames vs {seconds:.3f} s of audio")
    words = read_align(os.path.join(clips_dir, clip_id + ".align"))
    return {
        "id": clip_id,
        "columns": columns,
        "stats": stats,
        "wav": wav,
        "samples": samples,
        "rate": rate,
        "seconds": seconds,
        "words": words,
        "text": align_text(words),
        "opening": lip_height(columns),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description="Build the GRID corpus from the provided tracks.")
    ap.add_argument("--src", default=default_src(), help="GRID data folder (default: %(default)s)")
    ap.add_argument("--out", default=os.path.join(REPO, "corpora", "grid_s1"),
                    help="corpus folder to (re)build (default: %(default)s)")
    ap.add_argument("--png", help="also render one clip to this PNG")
    ap.add_argument("--png-clip", default="s1_bbaf2n", help="clip for --png (default: %(default)s)")
    args = ap.parse_args(argv)

    started = time.time()
    src_index = os.path.join(args.src, "index.csv")
    if not os.path.exists(src_index):
        print(f"import_grid: {src_index} not found; pass --src", file=sys.stderr)
        return 2
    with open(src_index, newline="") as f:
        src_rows = list(csv.DictReader(f))
    speaker_of = {r["clip"]: r["speaker"] for r in src_rows}
    provided_lag = {r["clip"]: int(r["probe_lag_frames"]) for r in src_rows
                    if r.get("probe_lag_frames", "") != ""}

    clips, rejected = [], []
    for n, row in enumerate(src_rows, 1):
        try:
            clips.append(import_clip(args.src, row["clip"]))
        except (NoFaceError, ValueError, OSError) as e:
            rejected.append({"id": row["clip"], "reason": str(e), "lag_frames": ""})
        if n % 100 == 0 or n == len(src_rows):
            print(f"  converted {n}/{len(src_rows)} clips", file=sys.stderr)

    predictor, results = sync_check.check_clips(clips)
    lag_of = {r["id"]: r["lag"] for r in results}
    counts, summary = sync_check.summarise(results)
    kept = []
    for clip in clips:
        lag = lag_of[clip["id"]]
        if abs(lag) >= sync_check.OUT_OF_SYNC_LAG:
            rejected.append({"id": clip["id"], "reason": f"out of sync: lag {lag:+d} frames",
                             "lag_frames": lag})
        else:
            kept.append(clip)

    os.makedirs(os.path.join(args.out, "report"), exist_ok=True)
    index_rows = []
    for clip in kept:
        shutil.copyfile(clip["wav"], os.path.join(args.out, clip["id"] + ".wav"))
        write_clip_csv(os.path.join(args.out, clip["id"] + ".csv"), clip["columns"])
        index_rows.append({
            "id": clip["id"], "speaker": speaker_of[clip["id"]], "language": LANGUAGE,
            "text": clip["text"], "seconds": f"{clip['seconds']:.3f}",
            "split": grid_split(clip["id"]),
        })
    write_index(os.path.join(args.out, "index.csv"), index_rows)
    stale = remove_stale_clips(args.out, {c["id"] for c in kept})

    # A predictor fitted on every clip, for checking clips imported later (import_video).
    sync_check.save_model(os.path.join(args.out, "report", "sync_model.npz"),
                          sync_check.fit_model(clips))
    sync_check.write_report(
        os.path.join(args.out, "report", "sync.csv"), predictor, results,
        extra={cid: {"provided_probe_lag": lag} for cid, lag in provided_lag.items()})
    with open(os.path.join(args.out, "report", "excluded.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["id", "reason", "lag_frames"], lineterminator="\n")
        w.writeheader()
        w.writerows(rejected)

    # The data's probe counts its lag the other way round (audio relative to mouth): on GRID s1
    # it agrees with -probe far better than with +probe, so compare with the negated value.
    probed = [c for c in lag_of if c in provided_lag]
    agree = [lag_of[c] == -provided_lag[c] for c in probed]
    within_one = [abs(lag_of[c] + provided_lag[c]) <= 1 for c in probed]
    agree_unflipped = [lag_of[c] == provided_lag[c] for c in probed]
    both_out = [c for c in probed if abs(lag_of[c]) >= sync_check.OUT_OF_SYNC_LAG
                and abs(provided_lag[c]) >= sync_check.OUT_OF_SYNC_LAG]
    probe_out = [c for c in probed if abs(provided_lag[c]) >= sync_check.OUT_OF_SYNC_LAG]
    splits = {}
    for row in index_rows:
        s = splits.setdefault(row["split"], {"clips": 0, "seconds": 0.0})
        s["clips"] += 1
        s["seconds"] += float(row["seconds"])
    elapsed = time.time() - started
    report = {
        "source": os.path.realpath(args.src),
        "clips_in_source": len(src_rows),
        "clips_in_corpus": len(kept),
        "excluded": len(rejected),
        "splits": {k: {"clips": v["clips"], "seconds": round(v["seconds"], 2)}
                   for k, v in sorted(splits.items())},
        "sync_predictor": predictor,
        "lag_distribution": {f"{k:+d}": v for k, v in counts.items()},
        "lag_equals_minus_provided_probe": f"{sum(agree)}/{len(agree)}",
        "lag_within_one_of_minus_provided_probe": f"{sum(within_one)}/{len(within_one)}",
        "lag_equals_provided_probe_unflipped": f"{sum(agree_unflipped)}/{len(agree_unflipped)}",
        "out_of_sync_by_provided_probe": len(probe_out),
        "out_of_sync_by_both": len(both_out),
        "median_peak_correlation": round(float(np.median([r["r_best"] for r in results])), 3),
        "max_lost_run": max((c["stats"]["max_lost_run"] for c in clips), default=0),
        "import_seconds": round(elapsed, 1),
    }
    with open(os.path.join(args.out, "report", "import.json"), "w") as f:
        json.dump(report, f, indent=2)
        f.write("\n")

    print(f"GRID import: {len(kept)} clips in {args.out}, {len(rejected)} excluded "
          f"({stale} stale files removed), {elapsed:.1f} s")
    for name, s in report["splits"].items():
        print(f"  {name}: {s['clips']} clips, {s['seconds']:.1f} s")
    print(f"  sync ({predictor} predictor):")
    for line in summary:
        print(f"    {line}")
    print(f"    vs the data's probe_lag_frames (sign flipped): same lag "
          f"{report['lag_equals_minus_provided_probe']}, within one frame "
          f"{report['lag_within_one_of_minus_provided_probe']} (unflipped: same "
          f"{report['lag_equals_provided_probe_unflipped']}); out of sync by the probe "
          f"{len(probe_out)}, by both {len(both_out)}")
    for r in rejected:
        print(f"  excluded {r['id']}: {r['reason']}")

    if args.png:
        import render_clip
        render_clip.render(args.out, args.png_clip,
                           os.path.join(args.src, "clips", args.png_clip + ".align"), args.png)
        print(f"  rendered {args.png_clip} to {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
