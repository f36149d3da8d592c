#!/usr/bin/env bash
# Snapshots do not depend on the rank count, and postproc/parallel_read.py reads them on
# another one. `stalkdem run` does not run on several ranks yet, so the snapshots come from
# test_snapshot_writer's ScatteredModelIntoFolder case (13 particles dealt out interleaved,
# stored shuffled, 16 bonds, 2 steps), written into $STALKDEM_SNAPSHOT_OUT:
#  - written on 3 ranks and on 1 rank, the two snapshots.h5 hold identical datasets and
#    attributes (compared with h5py, array by array);
#  - read on 2 ranks (MPI-IO driver when h5py has it) and on 2 ranks with plain opens,
#    parallel_read.py --check passes and its JSON summary (particles, bonds, sum of positions)
#    matches a serial read with postproc/stalkdem_h5.py;
#  - a copy with two particle rows swapped fails --check.
# Usage: snapshot_ranks.sh STALKDEM SOURCE_DIR BUILD_DIR "MPIEXEC FLAGS"
set -u
src="$2"; build="$3"; mpiexec_cmd="$4"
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

exit $fail
