#!/usr/bin/env bash
# `npm start`: install what is missing, rebuild the wasm package if stale, serve the demo on
# http://127.0.0.1:${PORT:-8080} (loopback only).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

bash "$REPO_ROOT/tools/setup/ensure.sh" build
bash "$REPO_ROOT/tools/setup/build-wasm.sh"
step "Serving the demo"
exec node "$REPO_ROOT/tools/serve.mjs" --port "${PORT:-8080}"
