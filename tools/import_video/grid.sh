#!/usr/bin/env bash
# Build a GRID corpus from the original GRID audio-visual distribution (Cooke, Barker, Cunningham
# and Shao 2006, CC BY 4.0): the speaker's videos GRID/<speaker>/*.mpg and the word alignments
# GRID/alignments/<speaker>/*.align. Every video is tracked with MediaPipe FaceMesh (the settings
# the GRID s1 tracks were made with), clips get ids <speaker>_<name> and the fixed GRID held-out
# split. Same environment as run.sh.
# Usage: tools/import_video/grid.sh GRID_DIR SPEAKER --out DIR [import_video options...]
#   e.g. tools/import_video/grid.sh ~/grid s1 --out corpora/grid_s1
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ "$#" -lt 2 ]; then
  echo "usage: tools/import_video/grid.sh GRID_DIR SPEAKER --out DIR [options]" >&2
  exit 2
fi
grid="$1"
speaker="$2"
shift 2
videos="$grid/$speaker"
aligns="$grid/alignments/$speaker"
[ -d "$videos" ] || { echo "grid.sh: no video folder $videos" >&2; exit 1; }
[ -d "$aligns" ] || { echo "grid.sh: no alignment folder $aligns" >&2; exit 1; }
shopt -s nullglob
files=("$videos"/*.mpg)
[ "${#files[@]}" -gt 0 ] || { echo "grid.sh: no .mpg videos in $videos" >&2; exit 1; }
exec "$here/run.sh" "${files[@]}" --align-dir "$aligns" --id-prefix "${speaker}_" --speaker "$speaker" "$@"
