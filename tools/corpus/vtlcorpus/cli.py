"""Command line: ``generate`` (default), ``check`` (sync check + manifest), ``render``."""

from __future__ import annotations

import argparse
import csv
import json
import multiprocessing as mp
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_OUT = REPO_ROOT / "corpora" / "vtl"

_worker = None


def _init_worker(out: str, iod_cm: float) -> None:
    from .quiet import silence_c_stdout

    silence_c_stdout()
    from .clip import Worker

    global _worker
    _worker = Worker(Path(out), iod_cm)


def _run(spec):
    try:
        meta = _worker.make(spec)
        return spec.id, {"seconds": meta["seconds"], "lag": meta["sync"]["lag_ms"], "cpu": sum(meta["cpu_s"].values())}, None
    except Exception as e:  # reported per clip; the run goes on
        return spec.id, None, f"{type(e).__name__}: {e}"


def _versions() -> dict:
    import vocaltractlab_cython as vtl

    from .espeak import Espeak

    return {"vocaltractlab_api": vtl.get_version(), "espeak_ng": Espeak().version()}


def _write_index(out: Path, plan, done: set[str]) -> None:
    tmp = out / "index.csv.tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["id", "speaker", "language", "text", "seconds", "split"])
        for s in plan:
            if s.id in done:
                meta = json.loads((out / "meta" / f"{s.id}.json").read_text())
                w.writerow([s.id, s.speaker, s.language, s.text, f"{meta['seconds']:.3f}", s.split])
    os.replace(tmp, out / "index.csv")


def _fmt(sec: float) -> str:
    sec = int(sec)
    return f"{sec // 3600}h{sec % 3600 // 60:02d}m{sec % 60:02d}s" if sec >= 3600 else f"{sec // 60}m{sec % 60:02d}s"


def generate(args) -> int:
    from .anatomy import ensure_speakers
    from .clip import is_done
    from .plan import make_plan

    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    plan = make_plan(args.seed)
    if args.limit:
        plan = plan[: args.limit]
    t0 = time.time()
    tracts = sorted({s.tract for s in plan})
    print(f"corpus -> {out}; {len(plan)} clips; vocal tracts {tracts}; building speaker files ...", flush=True)
    ensure_speakers(out, tracts)
    done = {s.id for s in plan if is_done(out, s)}
    todo = [s for s in plan if s.id not in done]
    print(f"{len(done)} clips already done and hash-verified, {len(todo)} to make with {args.workers} workers", flush=True)
    failures: dict[str, str] = {}
    audio_s = cpu_s = 0.0
    tty = sys.stderr.isatty()
    if todo:
        ctx = mp.get_context("spawn")
        with ctx.Pool(args.workers, initializer=_init_worker, initargs=(str(out), args.iod_cm), maxtasksperchild=40) as pool:
            for n, (cid, info, err) in enumerate(pool.imap(_run, todo), 1):
                if err:
                    failures[cid] = err
                    print(f"FAILED {cid}: {err}", flush=True)
                else:
                    done.add(cid)
                    audio_s += info["seconds"]
                    cpu_s += info["cpu"]
                    _write_index(out, plan, done)
                el = time.time() - t0
                eta = el / n * (len(todo) - n)
                lag = f"{info['lag']:+.0f} ms" if info else "-"
                line = (f"[{n}/{len(todo)}] {cid} sync lag {lag}; {audio_s / 60:.1f} min audio made, "
                        f"{audio_s / max(cpu_s, 1e-9):.2f} audio-s per CPU-s; elapsed {_fmt(el)}, ETA {_fmt(eta)}")
                print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
        if tty:
            print()
    _write_index(out, plan, done)
    wall = time.time() - t0
    rc = finalize(out, plan, args, {"wall_s_this_run": round(wall, 1), "clip_cpu_s_this_run": round(cpu_s, 1),
                                     "workers": args.workers, "clips_made_this_run": len(todo) - len(failures)})
    if failures:
        print(f"{len(failures)} clips failed: {sorted(failures)[:10]}", flush=True)
        return 1
    return rc


def finalize(out: Path, plan, args, run_info: dict | None = None) -> int:
    """Sync-check every finished clip from its files, write manifest.json; 0 when all pass."""
    import numpy as np

    from . import sync
    from .anatomy import VOCAL_TRACTS, ensure_speakers
    from .clip import is_done, sha256
    from .plan import personas, plan_hash

    done = [s for s in plan if is_done(out, s)]
    results, fails, lags = {}, [], []
    stats: dict[str, dict[str, list]] = {}
    seconds = {}
    for s in done:
        r = sync.check(out / f"{s.id}.wav", out / f"{s.id}.csv")
        results[s.id] = r.lag_frames
        lags.append(r.lag_ms)
        if not r.ok:
            fails.append((s.id, round(r.lag_ms, 1)))
        trk = sync.read_track(out / f"{s.id}.csv")
        st = stats.setdefault(s.tract, {"h": [], "w": []})
        st["h"].append(trk["y66"] - trk["y62"])
        st["w"].append(trk["x54"] - trk["x48"])
        seconds[s.id] = len(trk["frame"]) * 0.04
    lips = {}
    for tract, st in stats.items():
        h, w = np.concatenate(st["h"]), np.concatenate(st["w"])
        lips[tract] = {
            "lip_height_p1_p50_p99_max": [round(float(v), 4) for v in (*np.percentile(h, [1, 50, 99]), h.max())],
            "lip_width_min_p50_max": [round(float(v), 4) for v in (w.min(), np.median(w), w.max())],
        }
    by = {}
    for s in done:
        key = f"{s.split}/{s.language}"
        by.setdefault(key, {"clips": 0, "minutes": 0.0})
        by[key]["clips"] += 1
        by[key]["minutes"] = round(by[key]["minutes"] + seconds[s.id] / 60, 3)
    prev = {}
    mpath = out / "manifest.json"
    if mpath.exists():
        try:
            prev = json.loads(mpath.read_text())
        except ValueError:
            prev = {}
    runs = prev.get("runs", [])
    if run_info:
        runs.append({**run_info, "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
    verdict = sync.corpus_verdict(lags)
    ctx = mp.get_context("spawn")
    with ctx.Pool(1, initializer=_init_worker, initargs=(str(out), args.iod_cm)) as pool:
        versions = pool.apply(_versions)
    sentence_dir = Path(__file__).resolve().parent.parent / "sentences"
    manifest = {
        "generator": "tools/corpus (vtlcorpus)",
        "command": "tools/corpus/generate.sh " + " ".join(sys.argv[1:]),
        "seed": args.seed,
        "iod_cm": args.iod_cm,
        "plan_sha256": plan_hash(plan),
        "clips_planned": len(plan),
        "clips_done": len(done),
        "complete": len(done) == len(plan),
        "by_split_language": by,
        "tools": {"python": platform.python_version(),
                  **{p: metadata.version(p) for p in ("vocaltractlab-cython", "numpy", "scipy")}, **versions},
        "vocal_tracts": {k: {"description": v.description, "age_months": v.age_months, "male": v.male}
                         for k, v in VOCAL_TRACTS.items() if k in stats},
        "speaker_files_sha256": ensure_speakers(out, sorted(stats)),
        "personas": personas(),
        "sentence_files_sha256": {p.name: sha256(p) for p in sorted(sentence_dir.iterdir())},
        "sync_check": {"method": "sqrt of the inner-lip polygon area (25 fps, interpolated) vs log RMS energy "
                                 "(40 ms windows, 5 ms hop): the cross-correlation peak over -120..120 ms must "
                                 "round to 0 frames (|lag| < 20 ms); positive lag = mouth trails audio",
                       "passed": len(done) - len(fails),
                       "failed": [f"{c}: {l:+.1f} ms" for c, l in fails],
                       "lag_ms_p5_p50_p95": [round(float(v), 1) for v in np.percentile(lags, [5, 50, 95])] if lags else [],
                       "lag_ms_mean": round(float(np.mean(lags)), 2) if lags else None,
                       "corpus_median_within_ms": sync.MEDIAN_LAG_LIMIT_MS,
                       "corpus_median_ok": verdict.median_ok,
                       "max_clip_fail_share": sync.MAX_CLIP_FAIL_SHARE,
                       "content_miss_rate": round(sync.CONTENT_MISS_RATE, 4),
                       "clip_fails_allowed": verdict.allowed_misses,
                       "passed_corpus": verdict.ok},
        "mouth_ranges_iod": lips,
        "runs": runs,
        "files_sha256": {f"{s.id}.{ext}": json.loads((out / "meta" / f"{s.id}.json").read_text())["sha256"][f"{s.id}.{ext}"]
                         for s in done for ext in ("wav", "csv")},
    }
    manifest["files_sha256"]["index.csv"] = sha256(out / "index.csv")
    tmp = mpath.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(manifest, indent=1, ensure_ascii=False))
    os.replace(tmp, mpath)
    total = sum(seconds.values()) / 60
    if lags:
        p5, p50, p95 = np.percentile(lags, [5, 50, 95])
        print(f"sync check: {len(done) - len(fails)}/{len(done)} clips at lag 0 frames; lag ms p5/p50/p95 "
              f"{p5:+.1f}/{p50:+.1f}/{p95:+.1f}" + (f"; off lag 0: {fails[:20]}" if fails else ""))
    print(f"corpus: {len(done)}/{len(plan)} clips, {total:.1f} min; " + ", ".join(f"{k} {v['clips']} clips {v['minutes']:.1f} min" for k, v in sorted(by.items())))
    print(f"manifest: {mpath}")
    for line in verdict.lines:
        print(f"sync check: {line}")
    print("sync check " + ("passed" if verdict.ok else "FAILED"))
    return 0 if verdict.ok else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="generate.sh", description="VocalTractLab articulatory corpus generator")
    ap.add_argument("command", nargs="?", default="generate", choices=["generate", "check", "render"],
                    help="generate (default; ends with check), check (sync check + manifest), render (PNG of one clip)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="corpus directory (default: corpora/vtl in the repo root)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--seed", type=int, default=20261212, help="plan seed (default 20261212)")
    ap.add_argument("--limit", type=int, default=0, help="only the first N clips of the plan (for a quick try)")
    ap.add_argument("--iod-cm", type=float, default=9.0, help="outer eye-corner distance of the VTL face in cm (unit of the CSV)")
    ap.add_argument("--clip", help="render: clip id")
    ap.add_argument("--png", help="render: output PNG")
    args = ap.parse_args(argv)
    if args.command == "generate":
        return generate(args)
    from .plan import make_plan

    plan = make_plan(args.seed)
    if args.limit:
        plan = plan[: args.limit]
    if args.command == "check":
        return finalize(Path(args.out).resolve(), plan, args)
    if not args.clip or not args.png:
        ap.error("render needs --clip and --png")
    from .render import render

    render(Path(args.out).resolve(), args.clip, Path(args.png))
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
