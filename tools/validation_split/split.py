#!/usr/bin/env python3
"""Carve a validation split out of a corpus's training clips, for tuning without touching the
held-out split.

    tools/validation_split/split.py CORPUS OUT [--modulus 8] [--residue 2]

Writes OUT/index.csv holding only CORPUS's training clips: those with
CRC-32(id) mod MODULUS == RESIDUE become `test` (the validation clips), the rest stay `train`.
The clip files are symbolic links to CORPUS's (absolute paths), so nothing is copied. The
corpus's own held-out clips are left out entirely. Standard library only.
"""

import argparse
import csv
import os
import sys
import zlib


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("corpus")
    ap.add_argument("out")
    ap.add_argument("--modulus", type=int, default=8)
    ap.add_argument("--residue", type=int, default=2)
    a = ap.parse_args(argv)
    if a.modulus < 2 or not 0 <= a.residue < a.modulus:
        sys.exit("error: need --modulus >= 2 and 0 <= --residue < --modulus")
    src = os.path.abspath(a.corpus)
    index = os.path.join(src, "index.csv")
    try:
        with open(index, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            fields = reader.fieldnames
            rows = list(reader)
    except OSError as e:
        sys.exit(f"error: {index}: {e}")
    if not fields or "id" not in fields or "split" not in fields:
        sys.exit(f"error: {index}: no id/split columns")
    os.makedirs(a.out, exist_ok=True)
    kept, validation = [], 0
    for row in rows:
        if row["split"] != "train":
            continue
        if zlib.crc32(row["id"].encode("utf-8")) % a.modulus == a.residue:
            row["split"] = "test"
            validation += 1
        kept.append(row)
        for ext in (".wav", ".csv"):
            link = os.path.join(a.out, row["id"] + ext)
            if os.path.lexists(link):
                os.remove(link)
            os.symlink(os.path.join(src, row["id"] + ext), link)
    with open(os.path.join(a.out, "index.csv"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        w.writerows(kept)
    print(f"{a.out}: {len(kept) - validation} train, {validation} validation clips "
          f"(of {src}'s {len(kept)} training clips)")


if __name__ == "__main__":
    main()
