#!/usr/bin/env bash
# Import videos as corpus clips (ffmpeg + MediaPipe FaceMesh). Creates its own Python environment
# on first use (mediapipe==0.10.14 ships its model inside the wheel; nothing downloads at run time).
# Usage: tools/import_video/run.sh VIDEO... --out DIR [--speaker S] [--id-prefix P] [--align-dir D]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
. "$here/env.sh"
exec "$venv/bin/python" "$here/import_video.py" "$@"
