#!/usr/bin/env bash
# Snapshots do not depend on the rank count, and postproc/parallel_read.py reads them on
# another one. First, snapshots from test_snapshot_writer's ScatteredModelIntoFolder case
# (13 particles dealt out interleaved, stored shuffled, 16 bonds, 2 steps), written into
# $STALKDEM_SNAPSHOT_OUT:
#  - written on 3 ranks and on 1 rank, the two snapshots.h5 hold identical datasets and
#    attributes (compared with h5py, array by array);
#  - read on 2 ranks (MPI-IO driver when h5py has it) and on 2 ranks with plain opens,
#    parallel_read.py --check passes and its JSON summary (particles, bonds, sum of positions)
#    matches a serial read with postproc/stalkdem_h5.py;
#  - a copy with two particle rows swapped fails --check.
# Then a real `stalkdem run` on 3 ranks (the deck of cli_ranks.sh: the demo beam with a floor,
# a pivot hammer and a paddle, which fractures from step 187; 300 steps, snapshots every 100):
# parallel_read.py --check on 2 ranks passes on its last snapshot (MPI-IO when h5py has
# it) and on the step-200 one (plain opens), and each JSON summary matches a serial read of
# that snapshot with stalkdem_h5.py (481 particles, the bonds intact per summary.json).
# Usage: snapshot_ranks.sh STALKDEM SOURCE_DIR BUILD_DIR "MPIEXEC FLAGS"
set -u
exe="$1"; src="$2"; build="$3"; mpiexec_cmd="$4"
py=/usr/bin/python3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
expect() { if eval "$1"; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }

writer="$build/tests/test_snapshot_writer"
[ -x "$writer" ] || { echo "FAIL no $writer (build the test_snapshot_writer target)"; exit 1; }
filter=--gtest_filter=SnapshotWriter.ScatteredModelIntoFolder

# shellcheck disable=SC2086  # the mpiexec command and its flags are one string, split here
STALKDEM_SNAPSHOT_OUT="$tmp/np3" $mpiexec_cmd -n 3 "$writer" "$filter" > "$tmp/np3.log" 2>&1
expect "[ $? -eq 0 ] && [ -f $tmp/np3/snapshots.h5 ]" "3 ranks write snapshots.h5"
STALKDEM_SNAPSHOT_OUT="$tmp/np1" "$writer" "$filter" > "$tmp/np1.log" 2>&1
expect "[ $? -eq 0 ] && [ -f $tmp/np1/snapshots.h5 ]" "1 rank writes snapshots.h5"

"$py" - "$tmp/np1/snapshots.h5" "$tmp/np3/snapshots.h5" > "$tmp/same.log" 2>&1 <<'EOF'
import sys
import h5py
import numpy as np

def contents(path):
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
            for key, value in obj.attrs.items():
                out[f"{name}@{key}"] = np.asarray(value)
        f.visititems(visit)
    return out

a, b = contents(sys.argv[1]), contents(sys.argv[2])
assert sorted(a) == sorted(b), f"objects differ: {sorted(set(a) ^ set(b))}"
assert len(a) > 30, f"only {len(a)} objects"
for key in a:
    assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]), f"{key} differs"
print(f"{len(a)} datasets and attributes identical")
EOF
expect "[ $? -eq 0 ]" "1-rank and 3-rank files identical ($(tail -1 "$tmp/same.log"))"

# shellcheck disable=SC2086
$mpiexec_cmd -n 2 "$py" "$src/postproc/parallel_read.py" "$tmp/np3" --check > "$tmp/par.json" 2> "$tmp/par.err"
expect "[ $? -eq 0 ]" "parallel_read.py --check on 2 ranks"
# shellcheck disable=SC2086
$mpiexec_cmd -n 2 "$py" "$src/postproc/parallel_read.py" "$tmp/np3" --check --no-mpio > "$tmp/plain.json" 2> "$tmp/plain.err"
expect "[ $? -eq 0 ]" "parallel_read.py --check --no-mpio on 2 ranks"

"$py" - "$src/postproc" "$tmp/np3" "$tmp/par.json" "$tmp/plain.json" > "$tmp/cmp.log" 2>&1 <<'EOF'
import json
import math
import sys

sys.path.insert(0, sys.argv[1])
from stalkdem_h5 import read_snapshots

last = read_snapshots(sys.argv[2])[-1]
serial = {
    "step": last["step"],
    "particles": len(last["id"]),
    "bonds": len(last["bond_ids"]),
    "position_sum": [math.fsum(last["position"][:, c]) for c in range(3)],
}
assert serial["particles"] == 13 and serial["bonds"] == 14, serial
for path in sys.argv[3:]:
    with open(path) as f:
        lines = f.read().splitlines()
    assert len(lines) == 1, f"{path}: {len(lines)} lines"
    par = json.loads(lines[0])
    assert par["ranks"] == 2, par
    for key in ("step", "particles", "bonds"):
        assert par[key] == serial[key], (key, par[key], serial[key])
    for p, s in zip(par["position_sum"], serial["position_sum"]):
        # partial sums per rank, then summed: rounding may differ from the serial sum
        assert math.isclose(p, s, rel_tol=1e-12, abs_tol=1e-12), (par, serial)
    print(f"{path}: {par['driver']} matches the serial read")
EOF
expect "[ $? -eq 0 ]" "2-rank summaries equal the serial read"
[ "$fail" -eq 0 ] || cat "$tmp/cmp.log" "$tmp/par.err" "$tmp/plain.err"

# the check must be able to fail: two particle rows swapped
cp -r "$tmp/np3" "$tmp/bad"
"$py" - "$tmp/bad/snapshots.h5" <<'EOF'
import sys
import h5py
with h5py.File(sys.argv[1], "r+") as f:
    ids = f["step_0000000015/id"]
    row = ids[()]
    row[[2, 9]] = row[[9, 2]]
    ids[...] = row
EOF
# shellcheck disable=SC2086
$mpiexec_cmd -n 2 "$py" "$src/postproc/parallel_read.py" "$tmp/bad" --check > "$tmp/bad.out" 2>&1
expect "[ $? -ne 0 ] && grep -q 'ids not strictly increasing' $tmp/bad.out" "swapped rows fail --check"

# a real run on 3 ranks, read on 2
bash "$src/tests/parallel/cli_ranks.sh" --py deck "$src" "$tmp/deck"
# shellcheck disable=SC2086
$mpiexec_cmd -n 3 "$exe" run "$tmp/deck/deck.toml" --out "$tmp/run3" --quiet \
  --set simulation.duration=3e-4 --set output.snapshot_interval=1e-4 > "$tmp/run3.log" 2>&1
expect "[ $? -eq 0 ] && [ -f $tmp/run3/snapshots.h5 ]" "stalkdem run on 3 ranks writes snapshots.h5"
# shellcheck disable=SC2086
$mpiexec_cmd -n 2 "$py" "$src/postproc/parallel_read.py" "$tmp/run3" --check > "$tmp/run_last.json" 2> "$tmp/run_last.err"
expect "[ $? -eq 0 ]" "parallel_read.py --check on 2 ranks, last snapshot of the 3-rank run"
# shellcheck disable=SC2086
$mpiexec_cmd -n 2 "$py" "$src/postproc/parallel_read.py" "$tmp/run3" --check --step 200 --no-mpio \
  > "$tmp/run_200.json" 2> "$tmp/run_200.err"
expect "[ $? -eq 0 ]" "parallel_read.py --check --step 200 --no-mpio on 2 ranks, 3-rank run"
"$py" - "$src/postproc" "$tmp/run3" "$tmp/run_last.json" "$tmp/run_200.json" > "$tmp/run_cmp.log" 2>&1 <<'EOF'
import json
import math
import sys

sys.path.insert(0, sys.argv[1])
from stalkdem_h5 import read_snapshots

snaps = {s["step"]: s for s in read_snapshots(sys.argv[2])}
with open(sys.argv[2] + "/summary.json") as f:
    run = json.load(f)
assert run["ranks"] == 3 and run["steps"] == 300, run
assert sorted(snaps) == [0, 100, 200, 300], sorted(snaps)
for path, step in ((sys.argv[3], 300), (sys.argv[4], 200)):
    with open(path) as f:
        lines = f.read().splitlines()
    assert len(lines) == 1, f"{path}: {len(lines)} lines"
    par = json.loads(lines[0])
    s = snaps[step]
    serial = {"step": s["step"], "particles": len(s["id"]), "bonds": len(s["bond_ids"])}
    assert par["ranks"] == 2 and par["step"] == step, par
    for key in ("particles", "bonds"):
        assert par[key] == serial[key], (key, par[key], serial[key])
    assert serial["particles"] == run["particles"] == 481, (serial, run["particles"])
    if step == 300:
        # the run fractures before step 300: the last snapshot holds the intact bonds only
        assert run["bonds_broken"] > 0 and serial["bonds"] == run["bonds_intact"], (serial, run)
    for c in range(3):
        total = math.fsum(s["position"][:, c])
        # partial sums per rank, then summed: rounding may differ from the serial sum
        assert math.isclose(par["position_sum"][c], total, rel_tol=1e-12, abs_tol=1e-12), (par, total)
    print(f"step {step}: {par['driver']} read on 2 ranks = serial read ({serial['particles']} "
          f"particles, {serial['bonds']} bonds)")
print(f"{run['bonds_broken']} bonds broken, {run['bonds_intact']} intact in summary.json")
EOF
rc=$?
expect "[ $rc -eq 0 ]" "3-rank run read on 2 ranks equals the serial read ($(tr '\n' ';' < "$tmp/run_cmp.log"))"
[ $rc -eq 0 ] || cat "$tmp/run_cmp.log" "$tmp/run3.log" "$tmp/run_last.err" "$tmp/run_200.err"

exit $fail
