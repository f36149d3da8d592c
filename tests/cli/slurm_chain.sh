#!/usr/bin/env bash
# The Slurm job chain (runs/batch/slurm_chain.sh, the body of both sbatch scripts) with stub
# sbatch / scancel / srun and the real stalkdem on the fracturing demo deck:
#  1. job 1 submits its successor (afterany on itself, JOB_INDEX 2); srun sends SIGUSR1 to
#     the run (as Slurm's --signal=USR1@120 does): stalkdem checkpoints and exits 138, the job
#     ends 0 and does not cancel the successor;
#  2. the successor continues from the checkpoint to the end, submits its own successor and
#     cancels it (the run finished); the run's timeseries.csv equals an uninterrupted run's;
#  3. a job that starts after the end does nothing and submits nothing;
#  4. a failing run (a deck that does not exist) exits 2 and cancels its successor;
#  5. no successor past MAX_JOBS, none from a requeued job; a bad LAUNCHER fails before any
#     submission.
# Usage: slurm_chain.sh STALKDEM SOURCE_DIR
set -u
exe="$1"; src="$2"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
expect() { if eval "$1"; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }
mkdir -p "$tmp/bin" "$tmp/build"
ln -s "$exe" "$tmp/build/stalkdem"
cat > "$tmp/bin/sbatch" <<EOF
#!/usr/bin/env bash
echo "\$*" >> "$tmp/sbatch.log"
echo \$((1000 + \$(wc -l < "$tmp/sbatch.log")))
EOF
cat > "$tmp/bin/scancel" <<EOF
#!/usr/bin/env bash
echo "\$*" >> "$tmp/scancel.log"
EOF
# srun: runs the command; with SRUN_SIGNAL=1 it sends SIGUSR1 once the time loop has written
# a few rows of timeseries.csv (OUT is the folder of the run).
cat > "$tmp/bin/srun" <<'EOF'
#!/usr/bin/env bash
[ "${SRUN_SIGNAL:-0}" = 1 ] || exec "$@"
"$@" & pid=$!
for _ in $(seq 1 2000); do
  [ -f "$OUT/timeseries.csv" ] && [ "$(wc -l < "$OUT/timeseries.csv")" -ge 3 ] && break
  sleep 0.01
done
kill -USR1 $pid; wait $pid
EOF
chmod +x "$tmp/bin/"*
deck="$src/runs/demo/beam_impact.toml"
chain=("$src/runs/batch/slurm_chain.sh" runs/x.sbatch)
job() { (cd "$tmp" && env PATH="$tmp/bin:$PATH" BUILD="$tmp/build" "$@" bash "${chain[@]}" \
           >> "$tmp/jobs.log" 2>&1); }
lines() { [ -f "$1" ] && wc -l < "$1" || echo 0; }

"$exe" run "$deck" --out "$tmp/ref" --quiet > "$tmp/ref.log" 2>&1

job SLURM_JOB_ID=1 JOB_INDEX=1 DECK="$deck" OUT=out SRUN_SIGNAL=1
rc=$?
expect "[ $rc -eq 0 ] && [ -f $tmp/out/checkpoint.h5 ]" "job 1: interrupted by SIGUSR1, status $rc (0 expected), a checkpoint"
expect "grep -q '\"interrupted_by\": \"SIGUSR1\"' $tmp/out/summary.json" "job 1: summary.json says SIGUSR1"
expect "[ \"\$(cat $tmp/sbatch.log)\" = '--parsable --dependency=afterany:1 --export=ALL,JOB_INDEX=2 runs/x.sbatch' ]" \
  "job 1: successor submitted afterany:1 with JOB_INDEX=2"
expect "[ $(lines "$tmp/scancel.log") -eq 0 ]" "job 1: the successor is not cancelled"

job SLURM_JOB_ID=1001 JOB_INDEX=2 DECK="$deck" OUT=out
rc=$?
expect "[ $rc -eq 0 ] && grep -q 'continuing from out/checkpoint.h5' $tmp/jobs.log" "job 2: continues from the checkpoint, status $rc"
expect "grep -q '\"interrupted_by\": null' $tmp/out/summary.json && cmp -s $tmp/out/timeseries.csv $tmp/ref/timeseries.csv" \
  "job 2: runs to the end; timeseries.csv identical to the uninterrupted run"
expect "[ \"\$(sed -n 2p $tmp/sbatch.log)\" = '--parsable --dependency=afterany:1001 --export=ALL,JOB_INDEX=3 runs/x.sbatch' ] && [ \"\$(cat $tmp/scancel.log)\" = 1002 ]" \
  "job 2: its successor 1002 is cancelled (the run finished)"

job SLURM_JOB_ID=1002 JOB_INDEX=3 DECK="$deck" OUT=out
rc=$?
expect "[ $rc -eq 0 ] && [ $(lines "$tmp/sbatch.log") -eq 2 ] && grep -q 'the run is finished, nothing to do' $tmp/jobs.log" \
  "job 3: finished already, nothing submitted"

job SLURM_JOB_ID=5 JOB_INDEX=1 DECK=missing.toml OUT=bad
rc=$?
expect "[ $rc -eq 2 ] && [ $(lines "$tmp/sbatch.log") -eq 3 ] && [ \"\$(sed -n 2p $tmp/scancel.log)\" = 1003 ]" \
  "failing run: status $rc (2 expected), its successor cancelled"

job SLURM_JOB_ID=6 JOB_INDEX=20 MAX_JOBS=20 DECK=missing.toml OUT=bad2
job SLURM_JOB_ID=7 SLURM_RESTART_COUNT=1 DECK=missing.toml OUT=bad3
job SLURM_JOB_ID=8 LAUNCHER=bogus DECK="$deck" OUT=bad4
rc=$?
expect "[ $(lines "$tmp/sbatch.log") -eq 3 ] && [ $rc -eq 2 ] && grep -q 'LAUNCHER must be srun or mpirun, not bogus' $tmp/jobs.log" \
  "no successor past MAX_JOBS, from a requeued job or with a bad LAUNCHER (status $rc)"
[ $fail -eq 0 ] || { echo "--- jobs.log"; cat "$tmp/jobs.log"; }
exit $fail
