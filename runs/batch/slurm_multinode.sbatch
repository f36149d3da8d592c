#!/bin/bash
# Multi-node Slurm run of the crusher deck that resubmits itself until the run is finished,
# each job continuing from the last checkpoint. Submit from the repository root (every path is
# relative to it; the job runs in the submission folder):
#
#   sbatch runs/batch/slurm_multinode.sbatch
#
# The exact command of the first job (2 nodes x 32 ranks = 64 ranks):
#
#   srun build/stalkdem run runs/fixtures/crusher_free_hammers.toml --out out/crusher \
#       --set output.checkpoint_wall_interval=3600
#
# and of every later job, once out/crusher/checkpoint.h5 exists:
#
#   srun build/stalkdem run runs/fixtures/crusher_free_hammers.toml --out out/crusher \
#       --set output.checkpoint_wall_interval=3600 --restart out/crusher/checkpoint.h5
#
# With LAUNCHER=mpirun the job uses "mpirun -n $SLURM_NTASKS" instead of srun (Open MPI reads
# the Slurm allocation; use it when srun has no PMI/PMIx plugin for your MPI).
#
# Checkpoints and the wall-time limit: `--signal=USR1@120` has Slurm send SIGUSR1 to the
# job's tasks 120 s before the --time limit (SIGTERM at the limit); stalkdem writes a checkpoint
# within 100 steps and exits 138 (143), and the job ends as interrupted, not failed. A job
# killed without a signal (SIGKILL, a node failure) loses everything since its last checkpoint. checkpoint_wall_interval ([output], seconds of wall time, default 1800,
# checked every 100 steps) must therefore be well below the --time limit: here 3600 s for a
# 24 h limit, so that at most about an hour is lost per job. Keep it well above the time one
# checkpoint takes to write (the whole state), or the run does little else.
#
# Resubmission: at its start each job submits its successor with --dependency=afterany on
# itself, so the successor starts when this job ends for any reason, including the time limit
# (a job killed by Slurm gets no chance to submit anything afterwards). When stalkdem returns,
# the job cancels the successor if the run finished (summary.json written after the checkpoint)
# or failed (non-zero exit status: an input error does not heal by resubmitting). At most
# MAX_JOBS jobs (default 20) run in one chain. Stop a chain with scancel on the waiting job.
#
# Variables (sbatch --export=ALL,DECK=...,OUT=...): DECK, OUT, CHECKPOINT_WALL (s), BUILD (the
# folder holding stalkdem, default build), LAUNCHER (srun | mpirun), MAX_JOBS; they pass on to
# the successors. The job's body is runs/batch/slurm_chain.sh, shared with
# runs/crusher/slurm_crusher.sbatch (a requeued job submits no second successor). Edit the #SBATCH lines below for
# your machine rather than overriding them on the sbatch command line: such overrides apply to
# the first job only. The --output file goes to the submission folder; it cannot go to
# out/crusher unless that folder exists before submission (Slurm does not create it).
#SBATCH --job-name=stalkdem-crusher
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=24:00:00
#SBATCH --signal=USR1@120
#SBATCH --output=stalkdem-crusher-%j.out
set -euo pipefail
: "${SLURM_JOB_ID:?not inside a Slurm job: submit with sbatch runs/batch/slurm_multinode.sbatch}"
cd "${SLURM_SUBMIT_DIR:-.}"
export DECK=${DECK:-runs/fixtures/crusher_free_hammers.toml}
export OUT=${OUT:-out/crusher}
export CHECKPOINT_WALL=${CHECKPOINT_WALL:-3600}
exec bash runs/batch/slurm_chain.sh runs/batch/slurm_multinode.sbatch
