#!/usr/bin/env bash
# Audio/mouth sync check of a corpus directory. Creates its own Python environment on first use.
# Usage: tools/sync_check/run.sh CORPUS_DIR [--report FILE]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
. "$here/../lib/venv.sh"
venv_sync "$venv" "$here/requirements.txt" "sync_check: setting up $venv (first use)..."
exec "$venv/bin/python" "$here/sync_check.py" "$@"
