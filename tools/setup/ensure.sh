#!/usr/bin/env bash
# Installs what `npm start` (profile `build`) or `npm test` (profile `test`) needs and skips what
# is present. Every install comes from a package registry (rustup's target, crates, Debian, npm);
# nothing else is downloaded.
#
# Usage: bash tools/setup/ensure.sh build|test
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

profile="${1:-test}"
case "$profile" in
  build|test) ;;
  *) fail "unknown profile '$profile' (expected build or test)" ;;
esac

# The wasm-bindgen CLI must equal the wasm-bindgen crate in Cargo.lock exactly, or wasm-pack
# ignores it and tries a download of its own.
wasm_bindgen_version() {
  awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' \
    "$REPO_ROOT/Cargo.lock"
}

ensure_rust() {
  command -v cargo >/dev/null || fail "cargo not found: install the Rust toolchain (rustup) first"
  command -v rustup >/dev/null || fail "rustup not found: it is needed to add the wasm32 target"
  if rustup target list --installed | grep -qx wasm32-unknown-unknown; then
    info "ok: rust target wasm32-unknown-unknown"
  else
    info "installing: rust target wasm32-unknown-unknown"
    rustup target add wasm32-unknown-unknown
  fi

  local want have
  want="$(wasm_bindgen_version)"
  [ -n "$want" ] || fail "no wasm-bindgen entry in Cargo.lock"
  have="$(wasm-bindgen --version 2>/dev/null | awk '{ print $2 }' || true)"
  if [ "$have" = "$want" ]; then
    info "ok: wasm-bindgen-cli $have"
  else
    info "installing: wasm-bindgen-cli $want (found: ${have:-none}; takes 4-6 min on 2 cores)"
    # Not --locked: the CLI's own lock file names a crate version the registry does not serve.
    cargo install wasm-bindgen-cli --version "$want" --force
  fi

  if command -v wasm-pack >/dev/null; then
    info "ok: $(wasm-pack --version)"
  else
    info "installing: wasm-pack (takes about 5 min on 2 cores)"
    cargo install wasm-pack --locked
  fi
}

ensure_apt() {
  local missing=() pkg
  for pkg in "$@"; do
    if dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed'; then
      info "ok: $pkg (Debian)"
    else
      missing+=("$pkg")
    fi
  done
  [ "${#missing[@]}" -eq 0 ] && return 0
  info "installing (Debian): ${missing[*]}"
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || fail "need root or sudo to install: ${missing[*]}"
    sudo=(sudo)
  fi
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
}

ensure_npm() {
  command -v npm >/dev/null || fail "npm not found: install Node.js 18 or newer"
  local stamp="$REPO_ROOT/node_modules/.package-lock.json"
  if [ -f "$stamp" ] && [ ! "$REPO_ROOT/package-lock.json" -nt "$stamp" ]; then
    info "ok: node_modules (up to date with package-lock.json)"
  else
    info "installing: npm ci"
    (cd "$REPO_ROOT" && npm ci --no-audit --no-fund)
  fi
}

started="$(now)"
step "Checking tools for '$profile'"
ensure_rust
if [ "$profile" = test ]; then
  # chromium + chromium-driver: wasm-bindgen tests and Playwright; espeak-ng + sox: test speech;
  # ffmpeg: the MP3/OGG/FLAC files of the decoding tests (and tools/import_video).
  ensure_apt chromium chromium-driver espeak-ng sox ffmpeg
  ensure_npm
fi
info "tools ready ($(elapsed "$started"))"
