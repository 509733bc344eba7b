#!/usr/bin/env bash
# What a user of the wheel gets: build the wheel of this checkout, install it into a fresh
# virtual environment (pip's cache makes the big dependencies cheap after the first time), and
# from an empty temporary folder run the documented commands on a simulated flight and on the
# shipped real walk log. Exit status non-zero on the first failure. Used by .ci/run.
#   scripts/wheel_check.sh            (PYTHON=python3.12 to choose the interpreter)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
PY=${PYTHON:-python3}
TMP=$(mktemp -d "${TMPDIR:-/tmp}/slamnav-wheel.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
log() { printf '[wheel_check] %s\n' "$*" >&2; }

# a copy of the work tree, so that no stale build/ folder leaks into the wheel
mkdir -p "$TMP/src" "$TMP/dist" "$TMP/work"
tar -C "$ROOT" --exclude=./.git --exclude=./.venv --exclude=./build --exclude=./demo_out \
    --exclude=./out --exclude=./.hypothesis --exclude='*.egg-info' --exclude=__pycache__ -cf - . | tar -C "$TMP/src" -xf -
log "building the wheel"
"$PY" -m pip wheel -q --no-deps -w "$TMP/dist" "$TMP/src"
WHEEL=$(ls "$TMP/dist"/slamnav-*.whl)
log "installing $(basename "$WHEEL") into a fresh venv"
"$PY" -m venv "$TMP/venv"
"$TMP/venv/bin/python" -m pip install -q --upgrade pip
"$TMP/venv/bin/python" -m pip install -q "$WHEEL"
SLAMNAV="$TMP/venv/bin/slamnav"

cd "$TMP/work"  # no checkout here: everything must come from the installed package
log "simulate / run / eval from $(pwd)"
"$SLAMNAV" -q simulate paper_uav --duration 30 --out sim
"$SLAMNAV" -q run sim --estimator ekf --out r
"$SLAMNAV" -q eval r
for f in sim/flight.h5 sim/truth.csv r/trajectory.csv r/metrics.json r/run.json eval/comparison.txt; do
  [ -s "$f" ] || { log "missing output $f"; exit 1; }
done
WALK=$("$TMP/venv/bin/python" -c 'from slamnav.resources import walk_manifest; print(walk_manifest())')
log "the shipped walk log: $WALK"
"$SLAMNAV" -q run "$WALK" --estimator ekf --out walk
[ -s walk/trajectory.csv ] || { log "missing output walk/trajectory.csv"; exit 1; }
log "ok"
