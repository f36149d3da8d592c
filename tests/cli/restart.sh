#!/usr/bin/env bash
# Checkpoint and restart through the CLI, on the fracturing demo deck (1000 steps):
#  A: one run of 1000 steps.
#  B: the same deck stopped at step 600 (duration 6e-4; a checkpoint at the end), then rows a
#     killed run would have left behind are appended (steps past the checkpoint and a line cut
#     off mid-row), then `run --restart B/checkpoint.h5` with the full deck into the same folder.
# B's timeseries.csv, broken_bonds.csv and probe files must equal A's byte for byte, and the
# final snapshot's positions and velocities must be identical; no checkpoint.h5.tmp remains.
# SIGTERM mid-run: a checkpoint, exit 143, and the restart ends as the uninterrupted run.
# Bad restarts: a missing file, a file that is not a checkpoint, and a checkpoint of another
# deck give exit 2 and a message naming the file.
# Usage: restart.sh STALKDEM SOURCE_DIR
set -u
exe="$1"; src="$2"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
expect() { if eval "$1"; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }
ckstep() { /usr/bin/python3 -c "import h5py,sys; print(int(h5py.File(sys.argv[1],'r').attrs['step']))" "$1" 2>/dev/null; }
deck="$src/runs/demo/beam_impact.toml"
common=(--quiet --set output.snapshot_interval=2e-4)

"$exe" run "$deck" --out "$tmp/A" "${common[@]}" --set simulation.duration=1e-3 > "$tmp/a.log" 2>&1
expect "[ $? -eq 0 ]" "uninterrupted run"
"$exe" run "$deck" --out "$tmp/B" "${common[@]}" --set simulation.duration=6e-4 > "$tmp/b1.log" 2>&1
expect "[ $? -eq 0 ] && [ -f $tmp/B/checkpoint.h5 ]" "first part writes B/checkpoint.h5"
expect "[ ! -e $tmp/B/checkpoint.h5.tmp ]" "no temporary checkpoint left behind"
# what a run killed after its checkpoint leaves: later rows, the last one cut off
awk -F, '$2 > 600 && $2 <= 630' "$tmp/A/timeseries.csv" >> "$tmp/B/timeseries.csv"
expect "[ \$(awk -F, 'NR > 1 && \$2 > 600' $tmp/B/timeseries.csv | wc -l) -eq 3 ]" "three rows past the checkpoint appended"
printf '0.00064000000000000005,640,1.2' >> "$tmp/B/timeseries.csv"
"$exe" run "$deck" --out "$tmp/B" "${common[@]}" --set simulation.duration=1e-3 \
  --restart "$tmp/B/checkpoint.h5" > "$tmp/b2.log" 2>&1
expect "[ $? -eq 0 ]" "restart from step 600 to 1000"
for f in timeseries.csv broken_bonds.csv probe_impactor.csv probe_bond_under_impact.csv; do
  expect "cmp -s $tmp/A/$f $tmp/B/$f" "$f identical to the uninterrupted run"
done
/usr/bin/python3 - "$tmp" <<'PY' || fail=1
import sys, h5py, numpy as np
tmp = sys.argv[1]
a = h5py.File(tmp + "/A/snapshots.h5", "r"); b = h5py.File(tmp + "/B/snapshots.h5", "r")
g = "step_%010d" % 1000
ok = all(np.array_equal(a[g][k][...], b[g][k][...]) for k in ("id", "position", "velocity", "angular_velocity"))
print(("ok  " if ok else "FAIL") + " final snapshot identical (ids, positions, velocities, spins)")
steps = sorted(k for k in b.keys() if k.startswith("step_"))
print("     B snapshots: " + " ".join(s[5:].lstrip("0") or "0" for s in steps))
sys.exit(0 if ok else 1)
PY

# A real kill: the full demo (2500 steps) with a checkpoint every 200 steps, killed with
# SIGKILL once a checkpoint exists, then restarted; it must end as the uninterrupted run.
"$exe" run "$deck" --out "$tmp/E" "${common[@]}" > "$tmp/e.log" 2>&1
"$exe" run "$deck" --out "$tmp/K" "${common[@]}" --set output.checkpoint_steps=200 > "$tmp/k.log" 2>&1 &
pid=$!
for _ in $(seq 1 400); do [ -f "$tmp/K/checkpoint.h5" ] && break; sleep 0.01; done
sleep 0.2
kill -9 $pid 2>/dev/null; wait $pid 2>/dev/null
step=$(ckstep "$tmp/K/checkpoint.h5")
echo "     killed; last checkpoint at step $step"
"$exe" run "$deck" --out "$tmp/K" "${common[@]}" --set output.checkpoint_steps=200 \
  --restart "$tmp/K/checkpoint.h5" > "$tmp/k2.log" 2>&1
expect "[ $? -eq 0 ]" "restart after SIGKILL"
for f in timeseries.csv broken_bonds.csv probe_impactor.csv; do
  expect "cmp -s $tmp/E/$f $tmp/K/$f" "killed + restarted: $f identical to the uninterrupted run"
done

# An interrupt (a scheduler's time limit, kill, Ctrl-C): SIGTERM once the time loop runs. The
# run writes a checkpoint at its next 100-step check, says how to continue, exits 143
# (128 + SIGTERM) with summary.json interrupted_by "SIGTERM"; the restart ends as E. A
# checkpoint every 100 steps as well: the signal must be seen at steps where one is due anyway.
"$exe" run "$deck" --out "$tmp/T" "${common[@]}" --set output.checkpoint_steps=100 > "$tmp/t.log" 2>&1 &
pid=$!
for _ in $(seq 1 1000); do
  [ -f "$tmp/T/timeseries.csv" ] && [ "$(wc -l < "$tmp/T/timeseries.csv")" -ge 3 ] && break
  sleep 0.01
done
kill -TERM $pid; wait $pid
rc=$?
step=$(ckstep "$tmp/T/checkpoint.h5")
expect "[ $rc -eq 143 ] && [ -n '$step' ] && [ \$(( ${step:-1} % 100 )) -eq 0 ] && [ ${step:-2500} -lt 2500 ]" \
  "SIGTERM: exit $rc (143 expected), checkpoint at step ${step:-none}"
expect "grep -q 'SIGTERM received, checkpoint written to .*checkpoint.h5; continue with --restart' $tmp/t.log" \
  "SIGTERM: the message says how to continue, also with --quiet"
expect "grep -q '\"interrupted_by\": \"SIGTERM\"' $tmp/T/summary.json && grep -q '\"stopped_early\": false' $tmp/T/summary.json" \
  "SIGTERM: summary.json says interrupted_by SIGTERM"
"$exe" run "$deck" --out "$tmp/T" "${common[@]}" --set output.checkpoint_steps=100 \
  --restart "$tmp/T/checkpoint.h5" > "$tmp/t2.log" 2>&1
expect "[ $? -eq 0 ] && grep -q '\"interrupted_by\": null' $tmp/T/summary.json" "restart after SIGTERM runs to the end"
for f in timeseries.csv broken_bonds.csv probe_impactor.csv; do
  expect "cmp -s $tmp/E/$f $tmp/T/$f" "interrupted + restarted: $f identical to the uninterrupted run"
done

# bad restarts
"$exe" run "$deck" --out "$tmp/C" --quiet --restart "$tmp/nothing.h5" > "$tmp/c1.log" 2>&1
rc=$?
expect "[ $rc -eq 2 ] && grep -q 'nothing.h5: checkpoint file not found' $tmp/c1.log" "missing checkpoint: exit 2, named"
"$exe" run "$deck" --out "$tmp/C" --quiet --restart "$tmp/A/snapshots.h5" > "$tmp/c2.log" 2>&1
rc=$?
expect "[ $rc -eq 2 ] && grep -q 'snapshots.h5: not a stalkdem checkpoint' $tmp/c2.log" "not a checkpoint: exit 2, named"
"$exe" run "$src/runs/verification/chung_ooi/glass.toml" --out "$tmp/D" --quiet \
  --set simulation.duration=1e-6 > "$tmp/d.log" 2>&1
"$exe" run "$deck" --out "$tmp/C" --quiet --restart "$tmp/D/checkpoint.h5" > "$tmp/c3.log" 2>&1
rc=$?
expect "[ $rc -eq 2 ] && grep -q 'checkpoint.h5: does not belong to deck' $tmp/c3.log" "checkpoint of another deck: exit 2, named"
[ $fail -eq 0 ] && echo "restart ok" || { echo "FAIL: restart"; exit 1; }
