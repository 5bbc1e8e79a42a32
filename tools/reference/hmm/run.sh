#!/usr/bin/env bash
# Regenerates tests/fixtures/hmm/hmmlearn_reference.json with hmmlearn in a private venv.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../../.." && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
    echo "creating venv in $venv"
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --upgrade pip
    "$venv/bin/pip" install --quiet -r "$here/requirements.txt"
fi
mkdir -p "$repo/tests/fixtures/hmm"
"$venv/bin/python" "$here/make_fixture.py" "$repo/tests/fixtures/hmm/hmmlearn_reference.json"
