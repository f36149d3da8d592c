#!/usr/bin/env bash
# `--set KEY=VALUE`: repeatable dotted-path overrides (numeric segments index arrays of
# tables) change the deck before validation, and are validated like the deck.
# Expected numbers are computed here from the deck's values (Rayleigh step
# pi R sqrt(rho/G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)); bond counts from lattice
# geometry), not read from the program.
# Usage: set_overrides.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
deck="$tmp/deck.toml"
cp "$src/runs/demo/beam_impact.toml" "$deck"
failures=0
fail()
{
    echo "FAIL: $*"
    failures=$((failures + 1))
}

# field REPORT REGEX: first capture group of REGEX in a check report.
field()
{
    /usr/bin/python3 -c 'import re,sys; m=re.search(sys.argv[2], open(sys.argv[1]).read(), re.M); print(m.group(1) if m else "MISSING")' "$1" "$2"
}
# close A B TOL: |A - B| <= TOL
close()
{
    /usr/bin/python3 -c 'import sys; a,b,t=map(float,sys.argv[1:]); sys.exit(0 if abs(a-b)<=t else 1)' "$1" "$2" "$3"
}
# rayleigh R RHO E NU
rayleigh()
{
    /usr/bin/python3 -c 'import math,sys; r,rho,E,nu=map(float,sys.argv[1:]); G=E/(2*(1+nu)); print(repr(math.pi*r*math.sqrt(rho/G)/(0.1631*nu+0.8766)))' "$@"
}
# lattice_bonds NX NY NZ SPACING_MM CUTOFF_MM: site pairs closer than the cutoff
lattice_bonds()
{
    /usr/bin/python3 -c '
import sys
nx, ny, nz = map(int, sys.argv[1:4]); s, cut = map(float, sys.argv[4:6])
sites = [(i, j, k) for k in range(nz) for j in range(ny) for i in range(nx)]
print(sum(1 for a in range(len(sites)) for b in range(a + 1, len(sites))
          if sum((sites[a][c] - sites[b][c]) ** 2 for c in range(3)) * s * s < cut * cut))' "$@"
}
frac_re='^time step\s+\S+ s = ([0-9.]+) of critical'
rayl_re='Rayleigh ([0-9.eE+-]+) s'

# --- baseline
"$exe" check "$deck" >"$tmp/base" 2>&1 || fail "baseline check failed: $(cat "$tmp/base")"
base_frac=$(field "$tmp/base" "$frac_re")
r_skin=$(rayleigh 2e-3 1000 8.288e9 0.3)

# --- simulation.dt override: the printed fraction follows dt / Rayleigh step (Rayleigh is
# the critical step of the demo, see check_counts.sh), tolerance 1e-4 (4 printed decimals)
"$exe" check "$deck" --set simulation.dt=5e-7 >"$tmp/dt" 2>&1 || fail "check --set simulation.dt=5e-7 failed: $(cat "$tmp/dt")"
frac=$(field "$tmp/dt" "$frac_re")
want=$(/usr/bin/python3 -c "print(5e-7 / $r_skin)")
close "$frac" "$want" 1e-4 || fail "dt=5e-7: fraction $frac, want $want"
[ "$frac" != "$base_frac" ] || fail "fraction unchanged by --set simulation.dt ($frac)"
echo "ok   simulation.dt=5e-7: fraction $base_frac -> $frac (want $want)"

# --- repeated --set with an array index: materials.0.density changes the Rayleigh step
"$exe" check "$deck" --set simulation.dt=5e-7 --set materials.0.density=2000 >"$tmp/rho" 2>&1 ||
    fail "check with two --set failed: $(cat "$tmp/rho")"
r2=$(rayleigh 2e-3 2000 8.288e9 0.3)
got=$(field "$tmp/rho" "$rayl_re")
close "$got" "$r2" "$(/usr/bin/python3 -c "print(2e-5 * $r2)")" || fail "density=2000: Rayleigh $got, want $r2"
frac=$(field "$tmp/rho" "$frac_re")
want=$(/usr/bin/python3 -c "print(5e-7 / $r2)")
close "$frac" "$want" 1e-4 || fail "density=2000 and dt=5e-7: fraction $frac, want $want"
echo "ok   materials.0.density=2000 (with dt=5e-7): Rayleigh $got (want $r2), fraction $frac"

# --- array value and a bare-word length with a unit: counts and spacing of the lattice
"$exe" check "$deck" --set 'lattice.0.counts=[30, 4, 3]' --set 'lattice.0.spacing=4.5 mm' \
    >"$tmp/lat" 2>&1 || fail "check with lattice overrides failed: $(cat "$tmp/lat")"
got_p=$(field "$tmp/lat" '^particles\s+(\d+)')
got_b=$(field "$tmp/lat" '^bonds\s+(\d+)')
want_b=$(lattice_bonds 30 4 3 4.5 8)
[ "$got_p" = "$((30 * 4 * 3 + 1))" ] || fail "lattice override: $got_p particles, want $((30 * 4 * 3 + 1))"
[ "$got_b" = "$want_b" ] || fail "lattice override: $got_b bonds, want $want_b"
echo "ok   lattice.0.counts=[30,4,3], spacing=4.5 mm: $got_p particles, $got_b bonds (want $want_b)"

# --- a table the deck does not have ([output] removed) can be created by --set
/usr/bin/python3 - "$deck" "$tmp/no_output.toml" <<'EOF'
import sys
s = open(sys.argv[1]).read()
i, j = s.index("[output]"), s.index("[[materials]]")
open(sys.argv[2], "w").write(s[:i] + s[j:])
EOF
"$exe" check "$tmp/no_output.toml" --set output.snapshots=false >"$tmp/out" 2>&1 ||
    fail "--set output.snapshots on a deck without [output] failed: $(cat "$tmp/out")"

# --- invalid overrides: exit 2, the message names the key, `run` creates nothing
# expect_set_error NAME MESSAGE_PART --set ...
expect_set_error()
{
    local name="$1" part="$2"
    shift 2
    "$exe" run "$deck" --out "$tmp/out_$name" --quiet "$@" >/dev/null 2>"$tmp/stderr"
    local rc=$?
    if [ "$rc" -ne 2 ] || ! grep -qF -- "$part" "$tmp/stderr" || [ -e "$tmp/out_$name" ]; then
        fail "[$name] exit $rc (want 2), want message with \"$part\", no output folder; stderr:"
        sed 's/^/     | /' "$tmp/stderr"
    else
        echo "ok   [$name] $(head -1 "$tmp/stderr")"
    fi
}
expect_set_error negative_density "key 'materials[0].density': expected a density > 0" --set materials.0.density=-5
expect_set_error poisson "key 'materials[1].poisson_ratio'" --set materials.1.poisson_ratio=0.7
expect_set_error restitution "key 'interactions[2].restitution'" --set interactions.2.restitution=1.5
expect_set_error not_a_number "key 'simulation.dt': expected a number" --set simulation.dt=abc
expect_set_error zero_dt "key 'simulation.dt': expected a time step > 0" --set simulation.dt=0
expect_set_error bad_unit "key 'lattice[0].radius'" --set 'lattice.0.radius=2 furlongs'
expect_set_error unknown_key "key 'simulation.dtt': unknown key" --set simulation.dtt=1e-6
expect_set_error unknown_nested_key "key 'materials[0].foo': unknown key" --set materials.0.foo.bar=1
expect_set_error unknown_table "key 'simulaton': unknown key" --set simulaton.dt=1e-6
expect_set_error steps_and_duration "key 'simulation.steps'" --set simulation.steps=10
expect_set_error probe_id "key 'probes[1].ids': no particle has id 12345" --set 'probes.1.ids=[1, 12345]'
expect_set_error unknown_material "key 'lattice[0].material': unknown material" --set lattice.0.material=wood
expect_set_error no_equals "--set 'simulation.dt'" --set simulation.dt
expect_set_error empty_key "--set '=1'" --set =1
expect_set_error index_out_of_range "index 7 out of range" --set materials.7.density=1
expect_set_error index_not_a_number "'materials.first' is an array" --set materials.first.density=1
expect_set_error through_a_value "'simulation.dt.x' is not a table" --set simulation.dt.x=1
expect_set_error stray_quote "--set title=a\"b" --set 'title=a"b'
# the later of two --set of one key wins; an invalid last one is caught
expect_set_error last_wins "key 'simulation.dt'" --set simulation.dt=5e-7 --set simulation.dt=-1

# --- run --set simulation.duration changes the number of steps in summary.json
if "$exe" run "$deck" --out "$tmp/short" --quiet --set simulation.duration=2e-5 \
    --set output.snapshots=false >"$tmp/stdout" 2>"$tmp/stderr"; then
    /usr/bin/python3 - "$tmp/short" <<'EOF' || failures=$((failures + 1))
import json, math, os, sys
d = sys.argv[1]
s = json.load(open(os.path.join(d, "summary.json")))
want_steps = round(2e-5 / 1e-6)
problems = []
if s["steps"] != want_steps:
    problems.append("steps %r, want %d" % (s["steps"], want_steps))
if not math.isclose(s["time"], 2e-5, rel_tol=1e-9):
    problems.append("time %r, want 2e-5" % s["time"])
if os.path.exists(os.path.join(d, "snapshots.h5")):
    problems.append("snapshots.h5 written although output.snapshots=false")
if problems:
    print("FAIL: run --set simulation.duration=2e-5: " + "; ".join(problems))
    sys.exit(1)
print("ok   run --set simulation.duration=2e-5: %d steps, t = %g s, no snapshots" % (s["steps"], s["time"]))
EOF
else
    fail "run --set simulation.duration=2e-5 failed: $(cat "$tmp/stderr")"
fi

if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)"
    exit 1
fi
echo "all --set cases passed"
