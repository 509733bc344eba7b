#!/usr/bin/env bash
# One script behind the README's two commands:
#   scripts/bootstrap.sh demo [ARGS...]   set everything up, then run `slamnav demo ARGS...`
#   scripts/bootstrap.sh test [ARGS...]   set everything up, then run the test suite (pytest ARGS...)
#   scripts/bootstrap.sh setup            only set up
# Set-up (idempotent, fast when already done): the Debian packages a bare machine lacks
# (libusb-1.0-0 for open3d, libgomp1, libgl1; python3-venv if venv is missing), a virtual
# environment in .venv, slamnav installed in it with its test extras, and its numba kernels
# compiled into numba's cache (`slamnav warmup`), so that no first run pauses to compile.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
PY=${PYTHON:-python3}
VENV="$ROOT/.venv"

log() { printf '[bootstrap] %s\n' "$*" >&2; }

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; elif command -v sudo >/dev/null 2>&1; then sudo "$@"; else
    log "need root for: $*"; return 1; fi
}

apt_install() {
  local missing=()
  for p in "$@"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
  if [ "${#missing[@]}" -gt 0 ] && command -v apt-get >/dev/null 2>&1; then
    log "installing Debian packages: ${missing[*]}"
    as_root apt-get update -qq
    DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
}

setup() {
  "$PY" -c 'import sys; assert sys.version_info >= (3, 11), sys.version' \
    || { log "Python 3.11 or newer is required ($PY)"; exit 1; }
  apt_install libusb-1.0-0 libgomp1 libgl1
  if [ ! -x "$VENV/bin/python" ]; then
    if ! "$PY" -m venv "$VENV" 2>/dev/null; then
      rm -rf "$VENV"
      apt_install python3-venv
      "$PY" -m venv "$VENV"
    fi
  fi
  local stamp="$VENV/.slamnav-installed"
  local want
  want=$(cat pyproject.toml | sha256sum | cut -d' ' -f1)
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    log "installing slamnav and its dependencies into .venv (first time: about a minute)"
    local pip_log="$VENV/pip-install.log"
    if ! { "$VENV/bin/python" -m pip install --upgrade pip \
           && "$VENV/bin/python" -m pip install -e ".[test]"; } >"$pip_log" 2>&1; then
      tail -n 40 "$pip_log" >&2
      log "pip install failed; the full log is $pip_log"
      exit 1
    fi
    echo "$want" > "$stamp"
  fi
  warm
}

warm() {  # again whenever a kernel's source may have changed (numba would recompile it)
  local stamp="$VENV/.slamnav-warm" want
  want=$(cat pyproject.toml slamnav/ins/*.py slamnav/ekf/*.py | sha256sum | cut -d' ' -f1)
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    log "compiling the numba kernels into their cache (once per install: about a minute)"
    "$VENV/bin/slamnav" -q warmup >&2
    echo "$want" > "$stamp"
  fi
}

cmd=${1:-setup}
shift || true
case "$cmd" in
  setup) setup ;;
  demo) setup; exec "$VENV/bin/slamnav" demo "$@" ;;
  test) setup; exec "$VENV/bin/python" -m pytest "$@" ;;
  *) log "usage: scripts/bootstrap.sh demo|test|setup [ARGS...]"; exit 2 ;;
esac
