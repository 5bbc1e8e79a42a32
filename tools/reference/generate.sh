#!/usr/bin/env bash
# Regenerates tests/fixtures/frontend/reference_16k.{wav,json}, the reference test vectors of
# the acoustic front end. Needs python3 (with venv) and espeak-ng; makes its own virtual
# environment in tools/reference/.venv (git-ignored) on first use.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
. "$here/../lib/venv.sh"
venv_sync "$venv" "$here/requirements.txt" "reference: setting up $venv..."
"$venv/bin/python" "$here/make_frontend_reference.py"
