"""Video -> corpus clips: audio by ffmpeg, landmarks by MediaPipe FaceMesh, 25 fps by time.

Usage: tools/import_video/run.sh VIDEO... --out DIR [--speaker S] [--language en]
           [--id-prefix P] [--align-dir D] [--split auto|train|test] [--rate 16000]
           [--keep-tracks] [--no-sync-check] [--sync-model FILE]

Per video: the audio track becomes <id>.wav (mono PCM16, --rate Hz, 0 = keep the source rate);
every video frame goes through MediaPipe FaceMesh (legacy solutions.face_mesh API, the settings
the GRID tracks were made with); the vertex track is resampled to 25 fps by time (face frame k
is the image at k/25 s, interpolated linearly between the two video frames around it); then the
MediaPipe -> iBUG mapping of tools/import_grid/mp_to_ibug.py gives <id>.csv. The clips are
added to DIR/index.csv (rows of other ids are kept). With --keep-tracks the raw vertex track is
also written to DIR/report/tracks/<id>.mp.csv in the GRID data's column layout.
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(TOOLS, "import_grid"))
sys.path.insert(0, os.path.join(TOOLS, "sync_check"))

from corpus_writer import (INDEX_COLUMNS, align_text, auto_split, read_align,  # noqa: E402
                           write_index)
from mp_to_ibug import (EYE_CORNERS, IBUG_FROM_MEDIAPIPE, NOSE_BASE, NOSE_TIP,  # noqa: E402
                        NoFaceError, convert_track, lip_height, write_clip_csv)
import sync_check  # noqa: E402
from wavio import read_wav_mono  # noqa: E402

FACE_FPS = 25
# The vertices the GRID data's tracks hold (outer lip, inner lip, jaw, eye corners, nose tip).
GRID_TRACK_VERTICES = [
    61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291, 409, 270, 269, 267, 0, 37, 39, 40, 185,
    78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308, 415, 310, 311, 312, 13, 82, 81, 80, 191,
    172, 136, 150, 149, 176, 148, 152, 377, 400, 378, 379, 365, 397, 33, 263, 1,
]
KEPT_VERTICES = sorted(set(GRID_TRACK_VERTICES) | set(IBUG_FROM_MEDIAPIPE.values())
                       | set(NOSE_TIP.values()) | set(NOSE_BASE.values()) | set(EYE_CORNERS))


class VideoImportError(Exception):
    """A video that cannot become a clip; the message says why."""


def extract_audio(video, wav_out, rate):
    tmp = wav_out + ".tmp.wav"
    cmd = ["ffmpeg", "-nostdin", "-loglevel", "error", "-y", "-i", video, "-vn", "-ac", "1"]
    if rate:
        cmd += ["-ar", str(rate)]
    cmd += ["-c:a", "pcm_s16le", tmp]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise VideoImportError(f"ffmpeg could not extract audio: {result.stderr.strip()[-300:]}")
    os.replace(tmp, wav_out)


def track_video(video, face_mesh_factory):
    """Runs FaceMesh on every frame. Returns (times_s, found, vertices dict -> (n, 2) px, size)."""
    import cv2

    cap = cv2.VideoCapture(video)
    if not cap.isOpened():
        raise VideoImportError("OpenCV cannot open the video")
    fps = cap.get(cv2.CAP_PROP_FPS) or 0.0
    times, found, points = [], [], []
    width = height = 0
    with face_mesh_factory() as mesh:
        index = 0
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            pos_ms = cap.get(cv2.CAP_PROP_POS_MSEC)
            times.append(pos_ms / 1000.0 if pos_ms > 0 or index == 0 else np.nan)
            height, width = frame.shape[:2]
            result = mesh.process(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
            if result.multi_face_landmarks:
                lm = result.multi_face_landmarks[0].landmark
                points.append([(lm[v].x * width, lm[v].y * height) for v in KEPT_VERTICES])
                found.append(True)
            else:
                points.append([(np.nan, np.nan)] * len(KEPT_VERTICES))
                found.append(False)
            index += 1
    cap.release()
    if not times:
        raise VideoImportError("the video has no frames")
    times = np.array(times, dtype=np.float64)
    # Some containers report no timestamps; then the nominal rate is all there is.
    if np.isnan(times).any() or np.any(np.diff(times) <= 0):
        if fps <= 0:
            raise VideoImportError("the video has neither timestamps nor a frame rate")
        times = np.arange(len(found)) / fps
    pts = np.array(points, dtype=np.float64)  # (n, vertices, 2)
    vertices = {v: pts[:, j, :] for j, v in enumerate(KEPT_VERTICES)}
    return times, np.array(found, dtype=bool), vertices, (width, height)


def resample_to_face_rate(times, found, vertices):
    """Face frame k = the image at k/25 s, linear between the neighbouring video frames.

    Gaps are filled first (linear over time between tracked frames), so interpolation never
    mixes in a frame without a face; a face frame counts as found only if every video frame
    with weight in it was found."""
    times = times - times[0]
    n_out = int(np.floor(times[-1] * FACE_FPS + 1e-6)) + 1
    t_out = np.arange(n_out) / FACE_FPS
    if not found.any():
        raise NoFaceError("no video frame has a face")
    out = {}
    for v, xy in vertices.items():
        filled = np.stack([np.interp(times, times[found], xy[found, c]) for c in range(2)], axis=1)
        out[v] = np.stack([np.interp(t_out, times, filled[:, c]) for c in range(2)], axis=1)
    # The video frames that contribute to each output frame.
    right = np.clip(np.searchsorted(times, t_out, side="left"), 0, len(times) - 1)
    exact = np.isclose(times[right], t_out, atol=1e-6)
    left = np.where(exact, right, np.clip(right - 1, 0, len(times) - 1))
    found_out = found[left] & found[right]
    return t_out, found_out, out


def write_raw_track(path, t_out, found, vertices):
    """The GRID data's column layout: frame, time_s, found, iod_px, mp<k>_x, mp<k>_y."""
    left, right = (vertices[v] for v in EYE_CORNERS)
    iod = np.hypot(*(right - left).T)
    header = ["frame", "time_s", "found", "iod_px"]
    for v in GRID_TRACK_VERTICES:
        header += [f"mp{v}_x", f"mp{v}_y"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        for k in range(len(t_out)):
            row = [k, f"{t_out[k]:.3f}", int(found[k]), f"{iod[k]:.3f}"]
            for v in GRID_TRACK_VERTICES:
                row += [f"{vertices[v][k, 0]:.2f}", f"{vertices[v][k, 1]:.2f}"]
            w.writerow(row)


def clip_text(clip_id, video, align_dir):
    """The clip's words: from its GRID alignment (<align-dir>/<id>.align or <stem>.align, as
    the GRID distribution names them), else from <video>.txt, else empty. With --align-dir
    given, a clip without its alignment is an error rather than a clip without text."""
    stem = os.path.splitext(os.path.basename(video))[0]
    if align_dir:
        names = list(dict.fromkeys((clip_id, stem)))
        for name in names:
            path = os.path.join(align_dir, name + ".align")
            if os.path.exists(path):
                return align_text(read_align(path))
        tried = " or ".join(f"{name}.align" for name in names)
        raise VideoImportError(f"no alignment {tried} in {align_dir}")
    txt = os.path.splitext(video)[0] + ".txt"
    if os.path.exists(txt):
        with open(txt) as f:
            return " ".join(f.read().split())
    return ""


def face_mesh_factory():
    import mediapipe as mp

    return mp.solutions.face_mesh.FaceMesh(
        static_image_mode=False, max_num_faces=1, refine_landmarks=False,
        min_detection_confidence=0.5, min_tracking_confidence=0.5)


def import_video(video, args):
    stem = os.path.splitext(os.path.basename(video))[0]
    clip_id = args.id_prefix + stem
    # Before the costly tracking: a missing alignment rejects the clip at once.
    text = clip_text(clip_id, video, args.align_dir)
    wav = os.path.join(args.out, clip_id + ".wav")
    extract_audio(video, wav, args.rate)
    times, found, vertices, _ = track_video(video, face_mesh_factory)
    t_out, found_out, resampled = resample_to_face_rate(times, found, vertices)
    columns, stats = convert_track(resampled, found_out)
    samples, rate = read_wav_mono(wav)
    seconds = len(samples) / rate
    if abs(len(t_out) - seconds * FACE_FPS) > 1.0:
        raise VideoImportError(f"{len(t_out)} face frames vs {seconds:.3f} s of audio")
    if args.keep_tracks:
        tracks = os.path.join(args.out, "report", "tracks")
        os.makedirs(tracks, exist_ok=True)
        write_raw_track(os.path.join(tracks, clip_id + ".mp.csv"), t_out, found_out, resampled)
    video_fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 0.0
    return {
        "id": clip_id, "video": video, "columns": columns, "stats": stats, "wav": wav,
        "samples": samples, "rate": rate, "seconds": seconds, "opening": lip_height(columns),
        "text": text, "video_fps": video_fps,
        "video_frames": len(times),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description="Import videos as corpus clips.")
    ap.add_argument("videos", nargs="+", help="video files")
    ap.add_argument("--out", required=True, help="corpus folder (created or extended)")
    ap.add_argument("--speaker", default="spk", help="speaker id for the index (default: %(default)s)")
    ap.add_argument("--language", default="en", help="language code (default: %(default)s)")
    ap.add_argument("--id-prefix", default="", help="prefix for clip ids (e.g. s1_)")
    ap.add_argument("--align-dir", help="folder with the GRID <name>.align (or <id>.align) file of "
                                        "every video, for the text (the GRID distribution's "
                                        "alignments/<speaker>/)")
    ap.add_argument("--split", default="auto", choices=["auto", "train", "test"],
                    help="auto: GRID name rule, else CRC-32 rule (see docs/corpus-format.md)")
    ap.add_argument("--rate", type=int, default=16000,
                    help="audio sample rate, 0 keeps the source rate (default: %(default)s)")
    ap.add_argument("--keep-tracks", action="store_true", help="also write raw vertex tracks")
    ap.add_argument("--no-sync-check", action="store_true", help="keep clips whatever their lag")
    ap.add_argument("--sync-model",
                    help="ridge sync model from another import (e.g. corpora/grid_s1/report/"
                         "sync_model.npz); without it the predictor is fitted on these clips "
                         "(needs 10 or more) or, for fewer, the check only reports")
    args = ap.parse_args(argv)

    started = time.time()
    os.makedirs(os.path.join(args.out, "report"), exist_ok=True)
    clips, rejected = [], []
    for n, video in enumerate(args.videos, 1):
        t0 = time.time()
        try:
            clip = import_video(video, args)
            clips.append(clip)
            print(f"  [{n}/{len(args.videos)}] {clip['id']}: {clip['video_frames']} video frames "
                  f"at {clip['video_fps']:.2f} fps -> {len(clip['opening'])} face frames, "
                  f"{clip['stats']['found_frames']} with a face, {time.time() - t0:.1f} s",
                  file=sys.stderr)
        except (VideoImportError, NoFaceError, OSError) as e:
            rejected.append({"id": args.id_prefix + os.path.splitext(os.path.basename(video))[0],
                             "reason": str(e), "lag_frames": ""})
            print(f"  [{n}/{len(args.videos)}] {video}: rejected: {e}", file=sys.stderr)

    predictor, results = ("none", [])
    if clips and not args.no_sync_check:
        model = sync_check.load_model(args.sync_model) if args.sync_model else None
        predictor, results = sync_check.check_clips(clips, model)
    # The energy-only predictor is too crude to exclude clips by; it only reports.
    lag_of = {r["id"]: r["lag"] for r in results} if sync_check.is_reliable(predictor) else {}
    kept = []
    for clip in clips:
        lag = lag_of.get(clip["id"], 0)
        if abs(lag) >= sync_check.OUT_OF_SYNC_LAG:
            rejected.append({"id": clip["id"], "reason": f"out of sync: lag {lag:+d} frames",
                             "lag_frames": lag})
            os.remove(clip["wav"])
        else:
            kept.append(clip)

    index_path = os.path.join(args.out, "index.csv")
    rows = {}
    if os.path.exists(index_path):
        with open(index_path, newline="") as f:
            rows = {r["id"]: r for r in csv.DictReader(f)}
    for r in rejected:
        rows.pop(r["id"], None)
    for clip in kept:
        write_clip_csv(os.path.join(args.out, clip["id"] + ".csv"), clip["columns"])
        split = auto_split(clip["id"]) if args.split == "auto" else args.split
        rows[clip["id"]] = {"id": clip["id"], "speaker": args.speaker, "language": args.language,
                            "text": clip["text"], "seconds": f"{clip['seconds']:.3f}",
                            "split": split}
    write_index(index_path, [{k: r[k] for k in INDEX_COLUMNS} for _, r in sorted(rows.items())])

    if results:
        sync_check.write_report(os.path.join(args.out, "report", "video_sync.csv"), predictor, results)
    with open(os.path.join(args.out, "report", "video_excluded.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["id", "reason", "lag_frames"], lineterminator="\n")
        w.writeheader()
        w.writerows(rejected)
    elapsed = time.time() - started
    with open(os.path.join(args.out, "report", "video_import.json"), "w") as f:
        json.dump({"videos": len(args.videos), "imported": len(kept), "excluded": len(rejected),
                   "sync_predictor": predictor,
                   "lags": {r["id"]: r["lag"] for r in results},
                   "seconds": round(elapsed, 1)}, f, indent=2)
        f.write("\n")
    print(f"video import: {len(kept)} of {len(args.videos)} videos -> {args.out} "
          f"({len(rows)} clips in the index), {elapsed:.1f} s")
    if results:
        _, lines = sync_check.summarise(results)
        print(f"  sync ({predictor} predictor):")
        for line in lines:
            print(f"    {line}")
        if not sync_check.is_reliable(predictor):
            print(f"    fewer than {sync_check.MIN_CLIPS_FOR_RIDGE} clips and no --sync-model: "
                  "lags reported, no clip excluded")
    for r in rejected:
        print(f"  excluded {r['id']}: {r['reason']}")
    return 0 if kept or not args.videos else 1


if __name__ == "__main__":
    sys.exit(main())
