#!/usr/bin/env bash
# `npm run screenshot`: refreshes docs/screenshot.png. The playback browser test saves the page
# with the widest-open mouth of the test speech to test-results/screenshot.png (git-ignored, so
# `npm test` leaves the tree clean); this runs that test alone and copies the picture.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"

bash tools/setup/build-wasm.sh
step "Browser test that takes the screenshot"
npx playwright test e2e/app.spec.mjs -g 'playback: pause, seek'
cp test-results/screenshot.png docs/screenshot.png
info "updated docs/screenshot.png ($(stat -c %s docs/screenshot.png) bytes)"
