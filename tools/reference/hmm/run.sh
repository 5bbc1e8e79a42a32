#!/usr/bin/env bash
# Regenerates tests/fixtures/hmm/hmmlearn_reference.json with hmmlearn in a private venv.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../../.." && pwd)"
venv="$here/.venv"
. "$here/../../lib/venv.sh"
venv_sync "$venv" "$here/requirements.txt" "reference/hmm: setting up $venv..." --upgrade-pip
mkdir -p "$repo/tests/fixtures/hmm"
"$venv/bin/python" "$here/make_fixture.py" "$repo/tests/fixtures/hmm/hmmlearn_reference.json"
