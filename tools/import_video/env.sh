# Sourced by run.sh and check_grid.sh (which set $here): ffmpeg on PATH, the importer's Python
# environment in $here/.venv (created on first use), quiet MediaPipe logging.
venv="$here/.venv"
if ! command -v ffmpeg >/dev/null; then
  echo "import_video: ffmpeg is not on PATH (Debian: apt-get install -y ffmpeg)" >&2
  exit 2
fi
. "$here/../lib/venv.sh"
venv_sync "$venv" "$here/requirements.txt" "import_video: setting up $venv (first use, about 300 MB)..."
# MediaPipe and TensorFlow Lite log start-up chatter to stderr; keep warnings and errors.
export GLOG_minloglevel=2 TF_CPP_MIN_LOG_LEVEL=2 PYTHONWARNINGS="ignore::UserWarning"
