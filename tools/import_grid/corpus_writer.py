"""Writing a corpus directory: index.csv, clip files, split rules, GRID alignments."""

import csv
import os
import re
import zlib

INDEX_COLUMNS = ["id", "speaker", "language", "text", "seconds", "split"]
# GRID clip names: <command><colour><preposition><letter><digit><adverb>, e.g. bbaf2n; the
# digit is 1-9 or z (zero). Ids may carry a speaker prefix (s1_bbaf2n).
GRID_NAME = re.compile(r"^(?:s\d+_)?([bslp])([bgrw])([abiw])([a-z])([1-9z])([agnps])$")
SILENCE_WORDS = {"sil", "sp"}


def grid_split(clip_id):
    """The fixed held-out rule for GRID: test iff (letter index + digit) % 8 == 0.

    letter index: a = 0 ... z = 25; digit: z = 0, 1..9 as written. Every letter and every digit
    occurs in both splits, so no word is missing from training. s1: 100 of 789 clips (12.7 %).
    """
    m = GRID_NAME.match(clip_id)
    if not m:
        raise ValueError(f"{clip_id!r} is not a GRID clip name")
    letter = ord(m.group(4)) - ord("a")
    digit = 0 if m.group(5) == "z" else int(m.group(5))
    return "test" if (letter + digit) % 8 == 0 else "train"


def hash_split(clip_id):
    """Held-out rule for non-GRID names: test iff CRC-32 of the id is divisible by 8 (~12.5 %)."""
    return "test" if zlib.crc32(clip_id.encode("utf-8")) % 8 == 0 else "train"


def auto_split(clip_id):
    """GRID rule for GRID names, hash rule otherwise."""
    return grid_split(clip_id) if GRID_NAME.match(clip_id) else hash_split(clip_id)


def read_align(path):
    """GRID .align: list of (start_s, end_s, word); times are in 1/25000 s."""
    words = []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) == 3:
                words.append((int(parts[0]) / 25000.0, int(parts[1]) / 25000.0, parts[2]))
    return words


def align_text(words):
    """The spoken words of an alignment, without silence markers."""
    return " ".join(w for _, _, w in words if w not in SILENCE_WORDS)


def write_index(path, rows):
    """rows: dicts with INDEX_COLUMNS; text is quoted by the csv module when needed."""
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=INDEX_COLUMNS, lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({k: row[k] for k in INDEX_COLUMNS})
    os.replace(tmp, path)


def remove_stale_clips(out_dir, keep_ids):
    """Deletes <id>.wav/<id>.csv files of clips no longer in the corpus (keeps re-runs exact)."""
    removed = 0
    for name in os.listdir(out_dir):
        stem, ext = os.path.splitext(name)
        if ext in (".wav", ".csv") and stem not in keep_ids and name != "index.csv":
            os.remove(os.path.join(out_dir, name))
            removed += 1
    return removed
