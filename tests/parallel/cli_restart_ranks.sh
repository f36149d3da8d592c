#!/usr/bin/env bash
# Checkpoint on one rank count, restart on another: the deck of cli_ranks.sh (fracturing
# demo beam, floor, pivot hammer and paddle from STL, probes of every type), 1000 steps with
# `--set output.checkpoint_steps=400`, snapshots every 200 steps.
#  R: uninterrupted 1-rank run, the reference.
#  A: 3 ranks stopped at step 600 (duration 6e-4 instead of 1e-3; a checkpoint at the end),
#     then `--restart A/checkpoint.h5` with the full deck on 2 ranks into the same folder.
#  K: 3 ranks, killed with SIGKILL (the whole mpiexec process group) once its step-400
#     checkpoint is on disk, mid-way to step 800, then restarted on 4 ranks.
# A and K must end as R (the comparison of cli_ranks.sh): broken_bonds.csv and the particle,
# pair and bond probes byte for byte, timeseries.csv and group probes identical except the
# energy tallies (1e-9 relative), every snapshot of snapshots.h5 and bodies.h5 (the final one
# included) identical, summary.json counts equal.
#  S: 2 ranks interrupted with SIGUSR1 (to mpiexec), restarted on 3 ranks.
# A missing checkpoint under mpiexec -n 2: exit 2, the message names the file, no hang
# (timeout 60).
# Usage: cli_restart_ranks.sh STALKDEM SOURCE_DIR BUILD_DIR "MPIEXEC FLAGS"
set -u
exe="$1"; src="$2"; mpiexec_cmd="$4"
py=/usr/bin/python3
shared="$src/tests/parallel/cli_ranks.sh" # deck writer and comparison
tmp=$(mktemp -d)
killed_pid=""
cleanup() {
  # leftovers of the killed run's session, by id (processes this script started)
  if [ -n "$killed_pid" ]; then
    for p in $(ps -o pid= -s "$killed_pid" 2>/dev/null); do kill -9 "$p" 2>/dev/null; done
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
fail=0
expect() { if eval "$1"; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }
ckstep() { "$py" -c "import h5py,sys; print(int(h5py.File(sys.argv[1],'r').attrs['step']))" "$1" 2>/dev/null; }
laststep() { awk -F, 'END { print $2 }' "$1"; }

bash "$shared" --py deck "$src" "$tmp"
expect "[ $? -eq 0 ] && [ -f $tmp/deck.toml ]" "deck with floor, hammer, paddle and probes written"
run=(run "$tmp/deck.toml" --quiet --set output.snapshot_interval=2e-4)
full=(--set simulation.duration=1e-3)
ck=(--set output.checkpoint_steps=400)

start=$SECONDS
"$exe" "${run[@]}" "${full[@]}" --out "$tmp/R" > "$tmp/r.log" 2>&1
expect "[ $? -eq 0 ]" "R: 1 rank, 1000 steps uninterrupted ($((SECONDS - start)) s)"

# A: 600 steps on 3 ranks, the rest on 2
start=$SECONDS
# shellcheck disable=SC2086  # the mpiexec command and its flags are one string, split here
$mpiexec_cmd -n 3 "$exe" "${run[@]}" --set simulation.duration=6e-4 "${ck[@]}" --out "$tmp/A" > "$tmp/a1.log" 2>&1
rc=$?
step=$(ckstep "$tmp/A/checkpoint.h5")
expect "[ $rc -eq 0 ] && [ '$step' = 600 ]" "A: 3 ranks, steps 0-600, checkpoint at step ${step:-none} ($((SECONDS - start)) s)"
start=$SECONDS
# shellcheck disable=SC2086
$mpiexec_cmd -n 2 "$exe" "${run[@]}" "${full[@]}" "${ck[@]}" --out "$tmp/A" \
  --restart "$tmp/A/checkpoint.h5" > "$tmp/a2.log" 2>&1
rc=$?
expect "[ $rc -eq 0 ]" "A: --restart on 2 ranks, steps 600-1000 ($((SECONDS - start)) s)"
[ $rc -eq 0 ] || tail -5 "$tmp/a2.log"
echo "     A (3 ranks to 600, 2 ranks to 1000) against R:"
bash "$shared" --py compare "$tmp/R" "$tmp/A" 2 || fail=1

# K: 3 ranks killed after the step-400 checkpoint, restarted on 4
start=$SECONDS
# shellcheck disable=SC2086
setsid $mpiexec_cmd -n 3 "$exe" "${run[@]}" "${full[@]}" "${ck[@]}" --out "$tmp/K" > "$tmp/k1.log" 2>&1 &
killed_pid=$!
step=""
for _ in $(seq 1 1200); do # 60 s at most
  if [ -f "$tmp/K/checkpoint.h5" ]; then
    step=$(ckstep "$tmp/K/checkpoint.h5")
    [ -n "$step" ] && [ "$step" -ge 400 ] && break
  fi
  kill -0 "$killed_pid" 2>/dev/null || break
  sleep 0.05
done
alive=no
kill -0 "$killed_pid" 2>/dev/null && alive=yes
# Open MPI puts every rank in a process group of its own, and ranks outlive a killed mpiexec
# for a while (still writing outputs): SIGKILL to the process group of mpiexec and to those of
# its ranks at once, as a node failure would.
groups=$(ps -o pgid= -s "$killed_pid" 2>/dev/null | sort -u)
ngroups=$(echo "$groups" | grep -c .)
# shellcheck disable=SC2046
kill -9 -- $(for g in $groups; do echo "-$g"; done) 2>/dev/null
wait "$killed_pid" 2>/dev/null
for _ in $(seq 1 50); do
  left=$(ps -o pid= -s "$killed_pid" 2>/dev/null | wc -l)
  [ "$left" -eq 0 ] && break
  sleep 0.1
done
step=$(ckstep "$tmp/K/checkpoint.h5")
rows_to=$(laststep "$tmp/K/timeseries.csv")
expect "[ $alive = yes ] && [ $left -eq 0 ] && [ ! -f $tmp/K/summary.json ]" \
  "K: 3 ranks killed with SIGKILL while running ($((SECONDS - start)) s; $ngroups process groups, $left processes left)"
expect "[ -n '$step' ] && [ '$step' -ge 400 ] && [ '$step' -lt 1000 ] && [ \$(( $step % 400 )) -eq 0 ]" \
  "K: last checkpoint at step ${step:-none}, timeseries.csv written up to step $rows_to"
start=$SECONDS
# shellcheck disable=SC2086
$mpiexec_cmd -n 4 "$exe" "${run[@]}" "${full[@]}" "${ck[@]}" --out "$tmp/K" \
  --restart "$tmp/K/checkpoint.h5" > "$tmp/k2.log" 2>&1
rc=$?
expect "[ $rc -eq 0 ]" "K: --restart on 4 ranks, steps ${step:-?}-1000 ($((SECONDS - start)) s)"
[ $rc -eq 0 ] || tail -5 "$tmp/k2.log"
echo "     K (3 ranks killed past step ${step:-?}, 4 ranks to 1000) against R:"
bash "$shared" --py compare "$tmp/R" "$tmp/K" 4 || fail=1

# S: SIGUSR1 to mpiexec on 2 ranks (Open MPI passes it on to every rank without killing
# them; SIGTERM would do on one rank): every rank stops at the same 100-step check after a
# checkpoint, exit non-zero, summary.json interrupted_by "SIGUSR1"; restarted on 3 ranks.
start=$SECONDS
# shellcheck disable=SC2086
$mpiexec_cmd -n 2 "$exe" "${run[@]}" "${full[@]}" --out "$tmp/S" > "$tmp/s1.log" 2>&1 &
pid=$!
for _ in $(seq 1 1200); do
  [ -f "$tmp/S/timeseries.csv" ] && [ "$(wc -l < "$tmp/S/timeseries.csv")" -ge 3 ] && break
  sleep 0.05
done
kill -USR1 "$pid"; wait "$pid"
rc=$?
step=$(ckstep "$tmp/S/checkpoint.h5")
expect "[ $rc -ne 0 ] && [ -n '$step' ] && [ \$(( ${step:-1} % 100 )) -eq 0 ] && [ ${step:-1000} -lt 1000 ] && grep -q '\"interrupted_by\": \"SIGUSR1\"' $tmp/S/summary.json" \
  "S: SIGUSR1 on 2 ranks: exit $rc, checkpoint at step ${step:-none}, summary.json interrupted_by SIGUSR1 ($((SECONDS - start)) s)"
expect "[ \$(grep -c 'SIGUSR1 received, checkpoint written' $tmp/s1.log) -eq 1 ]" "S: one message (rank 0's)"
# shellcheck disable=SC2086
$mpiexec_cmd -n 3 "$exe" "${run[@]}" "${full[@]}" --out "$tmp/S" \
  --restart "$tmp/S/checkpoint.h5" > "$tmp/s2.log" 2>&1
rc=$?
expect "[ $rc -eq 0 ]" "S: --restart on 3 ranks, steps ${step:-?}-1000"
echo "     S (2 ranks interrupted at step ${step:-?}, 3 ranks to 1000) against R:"
bash "$shared" --py compare "$tmp/R" "$tmp/S" 3 || fail=1

# a missing checkpoint on 2 ranks: exit 2, named, no hang
start=$SECONDS
# shellcheck disable=SC2086
timeout 60 $mpiexec_cmd -n 2 "$exe" "${run[@]}" "${full[@]}" --out "$tmp/E" \
  --restart "$tmp/missing.h5" > "$tmp/e.log" 2>&1
rc=$?
expect "[ $rc -eq 2 ] && grep -q 'missing.h5: checkpoint file not found' $tmp/e.log" \
  "missing checkpoint on 2 ranks: exit $rc (2 expected, 124 = hung), $((SECONDS - start)) s, message: $(grep -m1 missing.h5 "$tmp/e.log")"

if [ $fail -eq 0 ]; then echo "cli_restart_ranks ok"; else echo "FAIL: cli_restart_ranks"; exit 1; fi
