#!/usr/bin/env bash
# One job of a self-resubmitting Slurm chain: the body shared by runs/batch/slurm_multinode.sbatch
# and runs/crusher/slurm_crusher.sbatch (their headers hold the #SBATCH lines, the defaults and
# the documentation). Called from the repository root inside a job:
#
#   bash runs/batch/slurm_chain.sh SCRIPT
#
# SCRIPT is the sbatch script the successor is submitted with. Environment: DECK, OUT (required),
# BUILD (folder of stalkdem, default build), CHECKPOINT_WALL (seconds; empty: the deck's own
# checkpoint_wall_interval), LAUNCHER (srun | mpirun), MAX_JOBS (default 20), JOB_INDEX (set by
# the chain), and Slurm's SLURM_JOB_ID, SLURM_NTASKS, SLURM_RESTART_COUNT.
#
# What the job does: unless the run has finished, it submits its successor with
# --dependency=afterany on itself (a job killed at its time limit gets no chance to submit
# anything afterwards), runs stalkdem (continuing from OUT/checkpoint.h5 if there is one), and
# then cancels the successor if the run finished or failed. A run interrupted by a signal
# (SIGUSR1 from `--signal=USR1@120`, SIGTERM at the limit) has written its checkpoint and exited
# 128 + the signal: the job then ends with status 0 and the successor continues. A requeued job
# (SLURM_RESTART_COUNT > 0) submits no second successor.
set -euo pipefail
script=${1:?usage: slurm_chain.sh SBATCH_SCRIPT}
: "${SLURM_JOB_ID:?not inside a Slurm job: submit with sbatch $script}"
: "${DECK:?DECK (the deck to run) is not set}"
: "${OUT:?OUT (the output folder) is not set}"
BUILD=${BUILD:-build}
CHECKPOINT_WALL=${CHECKPOINT_WALL:-}
LAUNCHER=${LAUNCHER:-srun}
MAX_JOBS=${MAX_JOBS:-20}
JOB_INDEX=${JOB_INDEX:-1}

# Finished: summary.json written after the last checkpoint by a run that was not interrupted.
# "Not older" rather than "newer": a run's final checkpoint and its summary can fall within
# one tick of the file-system clock and then carry the same time.
finished() {
    [ -f "$OUT/summary.json" ] && [ ! "$OUT/checkpoint.h5" -nt "$OUT/summary.json" ] &&
        grep -q '"interrupted_by": null' "$OUT/summary.json"
}
# Interrupted: stalkdem wrote a checkpoint on SIGUSR1 or SIGTERM and exited 128 + the signal.
interrupted() { [ "$1" -eq $((128 + 10)) ] || [ "$1" -eq $((128 + 15)) ]; }

case "$LAUNCHER" in
    srun) launch=(srun) ;;
    mpirun) launch=(mpirun -n "${SLURM_NTASKS:?SLURM_NTASKS is not set}") ;;
    *) echo "LAUNCHER must be srun or mpirun, not $LAUNCHER" >&2; exit 2 ;;
esac

if finished; then
    echo "$OUT/summary.json is not older than the checkpoint: the run is finished, nothing to do"
    exit 0
fi
mkdir -p "$OUT"

successor=""
if [ "$JOB_INDEX" -lt "$MAX_JOBS" ] && [ "${SLURM_RESTART_COUNT:-0}" -eq 0 ]; then
    successor=$(sbatch --parsable --dependency="afterany:${SLURM_JOB_ID}" \
        --export="ALL,JOB_INDEX=$((JOB_INDEX + 1))" "$script")
    echo "job $JOB_INDEX of at most $MAX_JOBS; successor $successor waits for this job"
fi

args=(run "$DECK" --out "$OUT")
if [ -n "$CHECKPOINT_WALL" ]; then
    args+=(--set "output.checkpoint_wall_interval=$CHECKPOINT_WALL")
fi
if [ -f "$OUT/checkpoint.h5" ]; then
    echo "continuing from $OUT/checkpoint.h5"
    args+=(--restart "$OUT/checkpoint.h5")
fi

rc=0
set -x
"${launch[@]}" "$BUILD/stalkdem" "${args[@]}" || rc=$?
set +x

if interrupted "$rc" && ! finished; then
    echo "stalkdem was interrupted (status $rc); ${successor:-a resubmission} continues" \
        "from $OUT/checkpoint.h5"
    exit 0
fi
if [ -n "$successor" ] && { [ "$rc" -ne 0 ] || finished; }; then
    echo "stalkdem exited with status $rc; cancelling the successor $successor"
    scancel "$successor"
fi
exit "$rc"
