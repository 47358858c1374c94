# Shared setup for scripts/run-default and scripts/test: installs what is missing.
# Debian packages (system) and a virtual environment .venv with the package.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# ASECLI_VENV: another checkout's venv for the dependencies (scripts/sanitize in a scratch
# clone uses the main checkout's instead of installing them all again).
VENV="${ASECLI_VENV:-$ROOT/.venv}"
APT_PACKAGES=(libeigen3-dev libsundials-dev libtomlplusplus-dev nlohmann-json3-dev libgtest-dev cmake
              ninja-build g++ ccache chromium)
# Both builds (the C++-only test tree and the Python package) compile the same engine
# sources with the same flags: ccache compiles them once. The compiler is named the same
# in both (scikit-build-core takes Python's g++, CMake alone would pick c++), since ccache
# keys on the compiler's name too. chromium: the headless check of the HTML reports
# (tests/python/test_report_html.py).
export CMAKE_CXX_COMPILER_LAUNCHER=ccache CXX="${CXX:-g++}"

log() { printf '==> [%4ss] %s\n' "$SECONDS" "$*" >&2; }  # seconds since the script started

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

ensure_apt() {
  local missing=() p
  for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then missing+=(python3-venv python3-dev); fi
  if [ "${#missing[@]}" -gt 0 ]; then
    log "installing Debian packages: ${missing[*]}"
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

# Every pip install into a venv of this project holds this lock (developers' editable
# installs take the same one), so two builds never write the venv or build/ at once.
BUILD_LOCK="${ASECLI_BUILD_LOCK:-/tmp/asecli-build.lock}"
STAMP="$VENV/.asecli-build-state"

# Incremental setup. The package is built without build isolation from the venv's own
# scikit-build-core and pybind11, so the CMake build dir (build/{wheel_tag}, see
# pyproject.toml) keeps stable compiler paths and ninja recompiles only what changed;
# an isolated build gets a new temporary pybind11 path each time and rebuilds it all.
# When the stamp in the venv records the current source hash and the installed files
# it produced, pip is not run at all. Dependencies are installed only when one is
# missing or of the wrong version. Build progress (phases, ninja's [n/N]) goes to
# stderr; the full output to build/pip-install.log, shown from the first error on failure.
ensure_venv() {
  local lock_fd
  exec {lock_fd}>>"$BUILD_LOCK"
  if ! flock -n "$lock_fd"; then
    log "waiting for $BUILD_LOCK (another build of asecli is running)"
    flock "$lock_fd"
  fi
  install_dependencies
  local now
  now="$("$VENV/bin/python" "$ROOT/scripts/install_state.py" state "$ROOT")"
  if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$now" ]; then
    log "asecli in $VENV is up to date with the sources: not rebuilding"
  else
    build_package
    "$VENV/bin/python" "$ROOT/scripts/install_state.py" state "$ROOT" >"$STAMP"
  fi
  exec {lock_fd}>&-
  export PATH="$VENV/bin:$PATH"
}

# The venv and the Python dependencies only, without building the package (what
# scripts/sanitize needs: it builds its own instrumented extension).
ensure_dependencies() {
  local lock_fd
  exec {lock_fd}>>"$BUILD_LOCK"
  flock "$lock_fd"
  install_dependencies
  exec {lock_fd}>&-
}

# Create the venv if needed and install the missing dependencies (lock held by the caller).
install_dependencies() {
  if [ ! -x "$VENV/bin/python" ]; then
    log "creating $VENV"
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip >&2
  fi
  local state=("$VENV/bin/python" "$ROOT/scripts/install_state.py")
  local missing text
  text="$("${state[@]}" missing "$ROOT")"
  mapfile -t missing <<<"$text"
  [ -n "$text" ] || missing=()
  if [ "${#missing[@]}" -gt 0 ]; then
    log "installing Python dependencies: ${missing[*]}"
    # One line per package on stderr (pip's errors go there unfiltered); then check the
    # result, not the filter's exit status.
    "$VENV/bin/python" -m pip install --progress-bar off "${missing[@]}" \
      | grep --line-buffered -E '^(Collecting|Processing|Installing|Successfully)' >&2 || true
    text="$("${state[@]}" missing "$ROOT")"
    if [ -n "$text" ]; then
      log "error: could not install" $text
      exit 1
    fi
  fi
}

# Build the C++ engine and the Python package and install them into the venv (called
# by ensure_venv with the lock held). Keeps an editable install editable.
build_package() {
  local mode=() what="" logfile="$ROOT/build/pip-install.log" rc=0
  if [ "$("$VENV/bin/python" "$ROOT/scripts/install_state.py" editable)" = editable ]; then
    mode=(-e)
    what=" (editable)"
  fi
  mkdir -p "$ROOT/build"
  log "building the C++ engine and installing asecli$what into $VENV (incremental;" \
      "full output in ${logfile#"$ROOT"/})"
  set +e
  PYTHONUNBUFFERED=1 "$VENV/bin/python" -m pip install -v --no-build-isolation --no-deps \
      "${mode[@]}" "$ROOT" 2>&1 \
    | tee "$logfile" \
    | grep --line-buffered -E '^ *(\*\*\* |\[[0-9]+/[0-9]+\] |Successfully installed)' >&2
  rc=${PIPESTATUS[0]}
  set -e
  if [ "$rc" -ne 0 ]; then
    log "error: building asecli failed (pip exit $rc); from $logfile:"
    if grep -q -E '^ *FAILED: |CMake Error' "$logfile"; then
      sed -n -E '/^ *FAILED: |CMake Error/,$p' "$logfile" | head -n 200 >&2
    else
      tail -n 60 "$logfile" >&2
    fi
    exit "$rc"
  fi
}
