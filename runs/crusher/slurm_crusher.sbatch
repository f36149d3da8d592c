#!/bin/bash
# The full crusher deck on a Slurm cluster, several nodes, as a chain of jobs that continues from
# the last checkpoint until the run is finished. Submit from the repository root (every path is
# relative to it; the job runs in the submission folder):
#
#   sbatch runs/crusher/slurm_crusher.sbatch
#   sbatch --export=ALL,DECK=runs/crusher/crusher_smoke.toml,OUT=out/crusher_smoke \
#       runs/crusher/slurm_crusher.sbatch
#
# The exact command of the first job (2 nodes x 16 ranks = 32 ranks):
#
#   srun build/stalkdem run runs/crusher/crusher_full.toml --out out/crusher_full
#
# and of every later job, once out/crusher_full/checkpoint.h5 exists:
#
#   srun build/stalkdem run runs/crusher/crusher_full.toml --out out/crusher_full \
#       --restart out/crusher_full/checkpoint.h5
#
# LAUNCHER=mpirun runs "mpirun -n $SLURM_NTASKS" instead of srun (Open MPI reads the Slurm
# allocation; use it where srun has no PMI/PMIx plugin for your MPI). BUILD (default build)
# is the folder holding stalkdem.
#
# Checkpoints: the deck writes one every checkpoint_wall_interval = 600 s of wall time and at
# the end. `--signal=USR1@120` has Slurm send SIGUSR1 to the job's tasks 120 s before the
# --time limit (and it sends SIGTERM at the limit): stalkdem then writes a checkpoint within
# 100 steps, exits 138 (or 143) and this job ends as interrupted, not failed, so nothing is
# lost; without the signal (a node failure, SIGKILL) at most ~10 minutes are. CHECKPOINT_WALL=<s>
# overrides it (--set output.checkpoint_wall_interval=<s>); keep it well below --time and well
# above the time one checkpoint takes to write.
#
# Requeue / resubmission: at its start each job submits its successor with
# --dependency=afterany on itself, so the successor starts when this job ends for any reason,
# the time limit included (a job killed by Slurm gets no chance to submit anything afterwards).
# When stalkdem returns, the job cancels the successor if the run finished (summary.json newer
# than checkpoint.h5) or failed (non-zero status: an input error does not heal by resubmitting).
# At most MAX_JOBS (20) jobs run in one chain; stop a chain with scancel on the waiting job.
# On a cluster that preempts jobs, enable `#SBATCH --requeue` (below, disabled by the second #)
# so that Slurm requeues a preempted job: it starts again from the top, finds the checkpoint and
# continues, and (SLURM_RESTART_COUNT > 0) submits no second successor. Whether a successor
# waiting "afterany" on a preempted-and-requeued job starts early depends on the Slurm version:
# with --requeue prefer MAX_JOBS=1 (no chain) and let requeueing do the continuing.
# Edit the #SBATCH lines for your machine rather than overriding them on the sbatch command
# line: such overrides apply to the first job only. The job's body is runs/batch/slurm_chain.sh,
# shared with runs/batch/slurm_multinode.sbatch.
#SBATCH --job-name=stalkdem-crusher
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=16
#SBATCH --cpus-per-task=1
#SBATCH --time=12:00:00
#SBATCH --signal=USR1@120
##SBATCH --requeue
#SBATCH --output=stalkdem-crusher-%j.out
set -euo pipefail
: "${SLURM_JOB_ID:?not inside a Slurm job: submit with sbatch runs/crusher/slurm_crusher.sbatch}"
cd "${SLURM_SUBMIT_DIR:-.}"
export DECK=${DECK:-runs/crusher/crusher_full.toml}
export OUT=${OUT:-out/crusher_full}
exec bash runs/batch/slurm_chain.sh runs/crusher/slurm_crusher.sbatch
