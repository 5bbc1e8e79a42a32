#!/usr/bin/env bash
# `npm test`: formatting, lints, native tests, the wasm build, the Rust tests compiled to wasm in
# headless Chromium, then the Playwright tests. Stops at the first failing step.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"

total_started="$(now)"
rm -f test-results/summary.txt
timings=()
run_step() {
  local name="$1"
  shift
  step "$name"
  local started
  started="$(now)"
  "$@"
  timings+=("$(printf '%-34s %s' "$name" "$(elapsed "$started")")")
}

# The browser tests of the crate: every tests/wasm_*.rs (other files in tests/ are native only).
wasm_test_args=()
for f in tests/wasm_*.rs; do
  [ -e "$f" ] && wasm_test_args+=(--test "$(basename "$f" .rs)")
done

wasm_browser_tests() {
  if [ "${#wasm_test_args[@]}" -eq 0 ]; then
    info "no tests/wasm_*.rs files"
    return
  fi
  # webdriver.json (repository root) points chromedriver at Debian's /usr/bin/chromium.
  wasm-pack test --headless --chrome --chromedriver /usr/bin/chromedriver -- "${wasm_test_args[@]}"
}

run_step "Tools" bash tools/setup/ensure.sh test
run_step "rustfmt (cargo fmt --all fixes it)" cargo fmt --all -- --check
run_step "TypeScript declarations (tsc)" npx tsc -p tests/types
run_step "clippy (native)" cargo clippy --all-targets -- -D warnings
if [ "${#wasm_test_args[@]}" -gt 0 ]; then
  run_step "clippy (wasm32)" cargo clippy --target wasm32-unknown-unknown --lib "${wasm_test_args[@]}" -- -D warnings
fi
run_step "cargo test" cargo test
run_step "wasm build" bash tools/setup/build-wasm.sh
run_step "Rust tests in headless Chromium" wasm_browser_tests
run_step "Playwright (e2e/)" npx playwright test

step "Summary"
for t in "${timings[@]}"; do info "$t"; done
info "$(printf '%-34s %s' "total" "$(elapsed "$total_started")")"
# The last line is the browser tests' own count, written by e2e/summary-reporter.mjs.
cat test-results/summary.txt
