#!/usr/bin/env bash
# Audio/mouth sync check of a corpus directory. Creates its own Python environment on first use.
# Usage: tools/sync_check/run.sh CORPUS_DIR [--report FILE]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
want="$(sha256sum "$here/requirements.txt" | cut -d' ' -f1)"
if [ "$(cat "$venv/.requirements.sha256" 2>/dev/null || true)" != "$want" ]; then
  echo "sync_check: setting up $venv (first use)..." >&2
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet -r "$here/requirements.txt"
  echo "$want" > "$venv/.requirements.sha256"
fi
exec "$venv/bin/python" "$here/sync_check.py" "$@"
