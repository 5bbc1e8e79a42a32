#!/usr/bin/env bash
# Draws docs/figure3.png (the paper's Figure 3 for one held-out GRID clip).
# Usage: tools/figure3/run.sh [clip-id] [extra figure3.py options]
# Needs target/release/lipsync (cargo build --release) and models/default.lsm.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
. "$here/../lib/venv.sh"
venv_sync "$venv" "$here/requirements.txt" "figure3: setting up $venv..." --upgrade-pip
clip="${1:-s1_bbaf3s}"
shift || true
"$venv/bin/python" "$here/figure3.py" --repo "$repo" --clip "$clip" --out "$repo/docs/figure3.png" "$@"
