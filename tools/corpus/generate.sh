#!/usr/bin/env bash
# One command: set up the venv, then generate (resumable) and sync-check the corpus.
#   tools/corpus/generate.sh [generate|check|render] [--out DIR] [--workers N] [--seed S] [--limit N]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/setup.sh"
# No `cd`: a relative --out is the caller's, as with any command.
export PYTHONPATH="$here${PYTHONPATH:+:$PYTHONPATH}"
exec "$here/.venv/bin/python" -u -m vtlcorpus.cli "$@"
