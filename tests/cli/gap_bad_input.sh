#!/usr/bin/env bash
# `stalkdem gap` refuses bad input with exit code 2 and a message naming the file, line or
# option, before it simulates anything: a measured table with a non-numeric value, a curve too
# short to reduce, a parameter file without the calibrated set, an out-of-range option. The
# runs folder must stay empty (nothing was started). Usage: gap_bad_input.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0
refused()
{
    # refused EXPECTED ARGS...: exit code 2, EXPECTED in the output, no run started
    local expected="$1"
    shift
    # (a minute at most: a check that regressed would start the whole diagnosis)
    out=$(timeout 60 "$exe" gap "$@" --out "$tmp/out" --runs-dir "$tmp/runs" 2>&1)
    rc=$?
    if [ "$rc" -ne 2 ]; then
        echo "FAIL: gap $* exited $rc (expected 2): $out"
        failures=$((failures + 1))
    elif ! grep -qF -- "$expected" <<< "$out"; then
        echo "FAIL: gap $*: no '$expected' in: $out"
        failures=$((failures + 1))
    fi
    if [ -n "$(ls -A "$tmp/runs" 2> /dev/null)" ]; then
        echo "FAIL: gap $* started a simulation"
        failures=$((failures + 1))
    fi
}

printf 'node_number,impact_energy_test_J\n2,3.9\n2,abc\n' > "$tmp/table.csv"
refused "$tmp/table.csv, line 3: impact_energy_test_J = 'abc'" paper --data "$tmp/table.csv"
mkdir -p "$tmp/curves"
printf 'displacement_m,force_N\n0,0\n' > "$tmp/curves/bending_node4.csv"
refused "bending_node4.csv: a curve needs at least 2 points" paper --curves "$tmp/curves"
printf '{"parameters": {"kn_lower": 1e11}}\n' > "$tmp/params.json"
refused "$tmp/params.json: parameters missing gf_lower" blind --params "$tmp/params.json"
refused "--crusher-time: '0' is not a number > 0" paper --crusher-time 0
refused "--jobs: '0' is not a whole number >= 1" blind --jobs 0
refused "--effects: unknown drag" paper --effects drag

[ "$failures" -eq 0 ] && echo "gap bad input: all refused"
exit $((failures > 0))
