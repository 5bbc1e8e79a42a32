#!/usr/bin/env bash
# The npm package's build around `npm pack` (package.json: prepack, postpack).
#
#   pack.sh prepack    builds the wasm engine (web/pkg) and puts the package users' README
#                      (web/README-package.md) in place of the repository's for the tarball
#   pack.sh postpack   puts the repository's README back
#
# npm always packs the root README.md, so the swap is the only way to ship a README written for
# package users. A pack interrupted between the two steps leaves the copy in .README.repo.md;
# the next prepack restores it first, so the repository's README is never lost.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"

saved=".README.repo.md"

restore() {
  if [ -f "$saved" ]; then
    mv "$saved" README.md
  fi
}

case "${1:-}" in
  prepack)
    restore
    bash tools/setup/build-wasm.sh
    # wasm-pack's web/pkg/.gitignore ("*") would keep the engine out of the tarball; an
    # .npmignore takes its place for npm (package.json's files list picks the two files).
    printf '# Written by tools/setup/pack.sh: npm reads this instead of .gitignore.\n' > web/pkg/.npmignore
    for f in web/pkg/lipsync_hmm.js web/pkg/lipsync_hmm_bg.wasm models/default.lsm web/README-package.md; do
      [ -f "$f" ] || fail "the package needs $f"
    done
    cp README.md "$saved"
    cp web/README-package.md README.md
    info "packing with web/README-package.md as README.md"
    ;;
  postpack)
    restore
    ;;
  *)
    fail "usage: pack.sh prepack|postpack"
    ;;
esac
