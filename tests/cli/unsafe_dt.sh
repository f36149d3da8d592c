#!/usr/bin/env bash
# A time step above simulation.max_dt_fraction (default 0.4) of the critical step is refused
# with exit 2 and a message naming "<file>:<line>" of simulation.dt, unless the deck sets
# allow_unsafe_dt = true or the command line has --allow-unsafe-dt.
# The demo's critical step is its Rayleigh step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) of the
# 2 mm lower-skin spheres (see check_counts.sh), computed here; dt is set to 0.39 and 0.41 of
# it to probe the limit from both sides.
# Usage: unsafe_dt.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail()
{
    echo "FAIL: $*"
    failures=$((failures + 1))
}
crit=$(/usr/bin/python3 -c 'import math; E,nu,rho,r=8.288e9,0.3,1000.0,2e-3; G=E/(2*(1+nu)); print(repr(math.pi*r*math.sqrt(rho/G)/(0.1631*nu+0.8766)))')
dt_below=$(/usr/bin/python3 -c "print('%.6e' % (0.39 * $crit))")
dt_above=$(/usr/bin/python3 -c "print('%.6e' % (0.41 * $crit))")
dt_big=2e-6 # 0.526 of critical

# make_deck DT [EXTRA_LINE]: the demo deck with this dt (and an extra [simulation] line)
make_deck()
{
    /usr/bin/python3 - "$src/runs/demo/beam_impact.toml" "$tmp/deck.toml" "$1" "${2:-}" <<'EOF'
import re, sys
src, dst, dt, extra = sys.argv[1:5]
lines = open(src).read().split("\n")
i = next(k for k, l in enumerate(lines) if re.match(r"dt = ", l))
lines[i] = "dt = " + dt
if extra:
    lines.insert(i + 1, extra)
open(dst, "w").write("\n".join(lines))
print(i + 1)
EOF
}

# refused NAME LINE_PREFIX [args]: check and run exit 2 naming LINE_PREFIX and simulation.dt
refused()
{
    local name="$1" at="$2"
    shift 2
    "$exe" check "$tmp/deck.toml" "$@" >/dev/null 2>"$tmp/stderr"
    local rc=$?
    if [ "$rc" -ne 2 ] || ! grep -qF -- "$at key 'simulation.dt'" "$tmp/stderr"; then
        fail "[$name] check: exit $rc (want 2), want \"$at key 'simulation.dt'\"; stderr: $(cat "$tmp/stderr")"
        return
    fi
    "$exe" run "$tmp/deck.toml" --out "$tmp/out_$name" --quiet "$@" >/dev/null 2>"$tmp/stderr"
    rc=$?
    if [ "$rc" -ne 2 ] || ! grep -qF -- "$at key 'simulation.dt'" "$tmp/stderr" || [ -e "$tmp/out_$name" ]; then
        fail "[$name] run: exit $rc (want 2), message or output folder wrong; stderr: $(cat "$tmp/stderr")"
        return
    fi
    echo "ok   [$name] refused: $(head -1 "$tmp/stderr")"
}

# accepted NAME [args]: check exits 0 and says the deck is valid
accepted()
{
    local name="$1"
    shift
    if "$exe" check "$tmp/deck.toml" "$@" >"$tmp/stdout" 2>"$tmp/stderr" &&
        grep -q "deck is valid" "$tmp/stdout"; then
        echo "ok   [$name] accepted: $(grep '^time step' "$tmp/stdout")"
    else
        fail "[$name] check refused: $(cat "$tmp/stderr")"
    fi
}

line=$(make_deck "$dt_below")
accepted below_limit
line=$(make_deck "$dt_above")
refused above_limit "$tmp/deck.toml:$line:"
accepted above_limit_cli_flag --allow-unsafe-dt
accepted above_limit_set --set simulation.allow_unsafe_dt=true
accepted above_limit_raised_fraction --set simulation.max_dt_fraction=0.5

line=$(make_deck "$dt_big")
refused big "$tmp/deck.toml:$line:"
refused big_fraction_too_low "$tmp/deck.toml:$line:" --set simulation.max_dt_fraction=0.5
refused big_explicitly_safe "$tmp/deck.toml:$line:" --set simulation.allow_unsafe_dt=false
# the dt of an override is reported at the --set text
refused big_from_set "--set simulation.dt=2e-6:1:" --set simulation.dt=2e-6
accepted big_cli_flag --allow-unsafe-dt

line=$(make_deck "$dt_big" "allow_unsafe_dt = true")
accepted big_deck_allows
refused big_deck_allows_set_revokes "$tmp/deck.toml:$line:" --set simulation.allow_unsafe_dt=false

# run accepts it with the flag (a few steps) and records the fraction
line=$(make_deck "$dt_big")
if "$exe" run "$tmp/deck.toml" --out "$tmp/unsafe_run" --quiet --allow-unsafe-dt \
    --set simulation.duration=1e-5 --set output.snapshots=false >/dev/null 2>"$tmp/stderr"; then
    /usr/bin/python3 -c '
import json, sys
s = json.load(open(sys.argv[1]))
f = s["dt_fraction_of_critical"]
ok = abs(f - 2e-6 / float(sys.argv[2])) < 1e-3 and s["steps"] == 5
print(("ok  " if ok else "FAIL") + " [run_unsafe] steps %d, dt fraction %.4f" % (s["steps"], f))
sys.exit(0 if ok else 1)' "$tmp/unsafe_run/summary.json" "$crit" || failures=$((failures + 1))
else
    fail "[run_unsafe] run --allow-unsafe-dt failed: $(cat "$tmp/stderr")"
fi

if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)"
    exit 1
fi
echo "all time-step limit cases passed"
