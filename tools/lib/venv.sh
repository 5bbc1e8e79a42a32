# Private Python virtual environments for the tools, kept in step with their requirements file.
# Sourced (not run) by tools/*/run.sh, setup.sh and friends:
#
#   . "$here/../lib/venv.sh"
#   venv_sync "$here/.venv" "$here/requirements.txt" "import_grid: setting up $here/.venv (first use)..."
#
# The venv records the sha256 of the requirements it was installed from in .requirements.sha256,
# so it is (re)installed on first use and whenever the requirements change, and left alone
# otherwise. VENV_PYTHON picks the interpreter that creates it (default python3).

# venv_current VENV REQUIREMENTS: succeeds when VENV was installed from this REQUIREMENTS file.
venv_current() {
  local venv="$1" requirements="$2" want
  want="$(sha256sum "$requirements" | cut -d' ' -f1)"
  [ -x "$venv/bin/python" ] && [ "$(cat "$venv/.requirements.sha256" 2>/dev/null || true)" = "$want" ]
}

# venv_install VENV REQUIREMENTS [--upgrade-pip]: creates VENV if needed, installs REQUIREMENTS
# (first upgrading pip when asked) and stamps it.
venv_install() {
  local venv="$1" requirements="$2" upgrade_pip="${3:-}" want
  want="$(sha256sum "$requirements" | cut -d' ' -f1)"
  [ -x "$venv/bin/python" ] || "${VENV_PYTHON:-python3}" -m venv "$venv"
  if [ "$upgrade_pip" = --upgrade-pip ]; then
    "$venv/bin/pip" install --quiet --disable-pip-version-check --upgrade pip
  fi
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$requirements"
  echo "$want" > "$venv/.requirements.sha256"
}

# venv_sync VENV REQUIREMENTS NOTE [--upgrade-pip]: unless VENV is current, prints NOTE to
# stderr and installs.
venv_sync() {
  local venv="$1" requirements="$2" note="$3"
  shift 3
  if ! venv_current "$venv" "$requirements"; then
    echo "$note" >&2
    venv_install "$venv" "$requirements" "$@"
  fi
}
