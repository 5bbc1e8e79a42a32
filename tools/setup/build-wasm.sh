#!/usr/bin/env bash
# Builds the wasm package into web/pkg/ when a Rust source, Cargo.toml, Cargo.lock or .cargo/ is newer
# than the last build (or with --force).
#
# wasm-opt stays off (Cargo.toml: [package.metadata.wasm-pack.profile.release] wasm-opt = false):
# Debian's binaryen corrupts the module, and npm's saves only ~19 % size at no measurable speed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

out="$REPO_ROOT/web/pkg"
stamp="$out/.build-stamp"

stale_inputs() {
  [ -f "$stamp" ] && [ -f "$out/lipsync_hmm_bg.wasm" ] && [ -f "$out/lipsync_hmm.js" ] || {
    echo "(no previous build)"
    return
  }
  (cd "$REPO_ROOT" && find src Cargo.toml Cargo.lock .cargo -newer "$stamp" -type f | head -n 3)
}

step "WebAssembly package (web/pkg)"
changed=""
if [ "${1:-}" != --force ]; then
  changed="$(stale_inputs)"
  if [ -z "$changed" ]; then
    info "up to date, skipping the build"
    exit 0
  fi
  info "rebuilding, changed: $(echo "$changed" | tr '\n' ' ')"
fi

started="$(now)"
# Touch the stamp first: a source edited during the build stays newer and triggers a rebuild.
mkdir -p "$out"
touch "$stamp.new"
(cd "$REPO_ROOT" && wasm-pack --log-level warn build --target web --out-dir web/pkg --no-typescript --release)
mv "$stamp.new" "$stamp"
info "built web/pkg/lipsync_hmm_bg.wasm: $(stat -c %s "$out/lipsync_hmm_bg.wasm") bytes ($(elapsed "$started"))"
