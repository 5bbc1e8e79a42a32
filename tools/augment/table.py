#!/usr/bin/env python3
"""Prints the condition tables written by `lipsync eval --conditions-out` side by side:
one row per condition, one column per file (exact offline / real-time lip-height r), and the
mean over the transformed conditions. Standard library only.

    tools/augment/table.py A.conditions.json B.conditions.json ...
"""

import json
import os
import sys


def main(paths):
    runs = []
    for p in paths:
        with open(p, encoding="utf-8") as f:
            runs.append((os.path.basename(p).replace(".conditions.json", ""), json.load(f)))
    if not runs:
        sys.exit("usage: table.py FILE.conditions.json ...")
    names = [r["condition"] for r in runs[0][1]]
    print("| condition | " + " | ".join(n for n, _ in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for i, c in enumerate(names):
        cells = []
        for _, rows in runs:
            r = rows[i] if i < len(rows) and rows[i]["condition"] == c else None
            cells.append("-" if r is None else
                         f"{r['exact_offline_lip_height_r']:.3f} / {r['realtime_lip_height_r']:.3f}")
        print(f"| {c} | " + " | ".join(cells) + " |")
    means = []
    for _, rows in runs:
        t = [r for r in rows if r["condition"] != "clean"]
        e = sum(r["exact_offline_lip_height_r"] for r in t) / max(len(t), 1)
        rt = sum(r["realtime_lip_height_r"] for r in t) / max(len(t), 1)
        means.append(f"{e:.3f} / {rt:.3f}")
    print("| mean of the transformed | " + " | ".join(means) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
