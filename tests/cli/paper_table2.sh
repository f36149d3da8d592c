#!/usr/bin/env bash
# The transcribed Table 2 of the paper (runs/paper/data/) reproduces every printed error, average
# and RMS error (runs/paper/check_table2.py exits 0), and the check can fail: a copy of the data
# with one test value raised by 10 %, or one printed average changed, must make it exit non-zero.
# Usage: paper_table2.sh STALKDEM SOURCE_DIR   (the executable is not used)
set -eu
src="$2"
script="$src/runs/paper/check_table2.py"
data="$src/runs/paper/data"
py=/usr/bin/python3

"$py" "$script"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# An unaltered copy passes, so the failures below come from the perturbations alone.
cp -r "$data" "$work/same"
"$py" "$script" --data-dir "$work/same" >/dev/null

# Row 1: impact test energy 3.92 J -> 4.312 J (+10 %).
cp -r "$data" "$work/row"
awk -F, -v OFS=, 'NR == 2 { $4 = $4 * 1.1 } { print }' "$data/table2_results.csv" >"$work/row/table2_results.csv"
if grep -q '^1,2,1,3.92,' "$work/row/table2_results.csv"; then
    echo "FAIL: the perturbation did not change the test value"
    exit 1
fi
rc=0
"$py" "$script" --data-dir "$work/row" >"$work/row.log" || rc=$?
if [ "$rc" -ne 1 ]; then
    cat "$work/row.log"
    echo "FAIL: a 10 % change of one test value gave exit status $rc, want 1"
    exit 1
fi
echo "perturbed test value rejected:"
grep MISMATCH "$work/row.log"

# Average bending error 5.95 -> 5.96.
cp -r "$data" "$work/avg"
sed 's/^average_error,bending_force,5\.95,/average_error,bending_force,5.96,/' "$data/table2_summary.csv" >"$work/avg/table2_summary.csv"
rc=0
"$py" "$script" --data-dir "$work/avg" >"$work/avg.log" || rc=$?
if [ "$rc" -ne 1 ]; then
    cat "$work/avg.log"
    echo "FAIL: a changed printed average gave exit status $rc, want 1"
    exit 1
fi
echo "perturbed average rejected:"
grep MISMATCH "$work/avg.log"
echo "paper table 2 ok"
