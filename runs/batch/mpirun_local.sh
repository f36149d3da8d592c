#!/usr/bin/env bash
# Workstation run on several MPI ranks (default 4) of the crusher deck, continuing from the last
# checkpoint when the output folder already holds one. Run it from anywhere; it works in the
# repository root (all paths below are relative to it):
#
#   bash runs/batch/mpirun_local.sh
#
# The exact command it runs, first time:
#
#   mpirun -n 4 build/stalkdem run runs/fixtures/crusher_free_hammers.toml --out out/crusher
#
# and, once out/crusher/checkpoint.h5 exists (after Ctrl-C, a crash or a power cut):
#
#   mpirun -n 4 build/stalkdem run runs/fixtures/crusher_free_hammers.toml --out out/crusher \
#       --restart out/crusher/checkpoint.h5
#
# The restart continues bit for bit and appends to the outputs in out/crusher (runs/README.md,
# [output]). A finished run also leaves a checkpoint (checkpoint_at_end = true): restarting it
# runs no step unless the deck's duration was raised, e.g. --set simulation.duration=0.2.
# Delete out/crusher to start again from t = 0.
#
# Variables: NP (ranks, 4; 1 runs stalkdem without mpirun), DECK
# (runs/fixtures/crusher_free_hammers.toml), OUT (out/crusher), BUILD (build: the folder holding
# stalkdem), MPIRUN (mpirun), MPIRUN_FLAGS (extra mpirun options, e.g. "--oversubscribe" when NP
# exceeds the cores; "--allow-run-as-root" is added when run as root). Further arguments go to
# stalkdem, e.g.
#   bash runs/batch/mpirun_local.sh --set output.checkpoint_wall_interval=600
set -euo pipefail
cd "$(dirname "$0")/../.."

NP=${NP:-4}
DECK=${DECK:-runs/fixtures/crusher_free_hammers.toml}
OUT=${OUT:-out/crusher}
BUILD=${BUILD:-build}
MPIRUN=${MPIRUN:-mpirun}
read -r -a mpirun_flags <<< "${MPIRUN_FLAGS:-}"
if [ "$(id -u)" -eq 0 ]; then
    mpirun_flags+=(--allow-run-as-root)
fi

if [ ! -x "$BUILD/stalkdem" ]; then
    echo "$BUILD/stalkdem not found: build it first (bash runs/setup.sh)" >&2
    exit 1
fi

args=(run "$DECK" --out "$OUT")
if [ -f "$OUT/checkpoint.h5" ]; then
    echo "continuing from $OUT/checkpoint.h5"
    args+=(--restart "$OUT/checkpoint.h5")
fi
set -x
if [ "$NP" -eq 1 ]; then
    exec "$BUILD/stalkdem" "${args[@]}" "$@"
fi
exec "$MPIRUN" "${mpirun_flags[@]}" -n "$NP" "$BUILD/stalkdem" "${args[@]}" "$@"
