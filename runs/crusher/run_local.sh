#!/usr/bin/env bash
# The crusher deck on several MPI ranks of one machine, continuing from the last checkpoint when
# the output folder holds one. Run from anywhere; paths are relative to the repository root:
#
#   bash runs/crusher/run_local.sh [RANKS] [BUILD_DIR] [OUT_DIR] [DECK] [stalkdem options...]
#
# Defaults: RANKS 2, BUILD_DIR build, OUT_DIR out/crusher_full, DECK runs/crusher/crusher_full.toml.
# The exact command of a first run with the defaults:
#
#   mpirun -n 2 build/stalkdem run runs/crusher/crusher_full.toml --out out/crusher_full
#
# and once out/crusher_full/checkpoint.h5 exists (the deck writes one every 600 s of wall time,
# checkpoint_wall_interval, and at the end; after Ctrl-C, a crash or a power cut):
#
#   mpirun -n 2 build/stalkdem run runs/crusher/crusher_full.toml --out out/crusher_full \
#       --restart out/crusher_full/checkpoint.h5
#
# The restart continues bit for bit and appends to the outputs in OUT_DIR. A finished run's
# checkpoint (checkpoint_at_end = true) restarts at its last step and runs nothing more unless
# the duration is raised, e.g. ... --set simulation.duration=0.8. Delete OUT_DIR to start again.
# With RANKS = 1 stalkdem runs without mpirun. Further arguments go to stalkdem, e.g.
#   bash runs/crusher/run_local.sh 2 build out/crusher_smoke runs/crusher/crusher_smoke.toml --quiet
# Variables: MPIRUN (mpirun), MPIRUN_FLAGS (e.g. "--oversubscribe" when RANKS exceeds the cores;
# "--allow-run-as-root" is added when run as root).
# It is runs/batch/mpirun_local.sh with the crusher's defaults.
set -euo pipefail
here="$(dirname "$0")"
NP=${1:-2} BUILD=${2:-build} OUT=${3:-out/crusher_full} DECK=${4:-runs/crusher/crusher_full.toml} \
    exec bash "$here/../batch/mpirun_local.sh" "${@:5}"
