#!/usr/bin/env bash
# Creates tools/corpus/.venv with the pinned Python packages and checks for espeak-ng.
# Idempotent: does nothing when everything is already in place.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
if ! { ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null; } | grep libespeak-ng.so.1 >/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "installing espeak-ng (apt)"; apt-get install -y espeak-ng >/dev/null
  else
    echo "error: libespeak-ng.so.1 not found; install the espeak-ng package" >&2; exit 1
  fi
fi
py="${PYTHON:-python3}"
if ! "$py" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)'; then
  echo "error: $py is not Python 3.11 (vocaltractlab-cython 0.0.17 ships a cp311 wheel); set PYTHON=" >&2; exit 1
fi
. "$here/../lib/venv.sh"
if venv_current "$venv" "$here/requirements.txt"; then exit 0; fi
VENV_PYTHON="$py" venv_install "$venv" "$here/requirements.txt"
echo "venv ready: $venv"
