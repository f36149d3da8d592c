#!/usr/bin/env bash
# `stalkdem run` gives the same outputs on 1, 2, 3 and 4 ranks. The deck is the bundled
# fracture demo (runs/demo/beam_impact.toml: bonded beam, prescribed impactor) with its beam
# in a group "beam", plus the plane floor, the free pivot hammer and the rotating paddle from
# STL of test_restart, and probes of every type (particle, two pairs, the demo's bond, a
# one-particle group and the 480-particle beam group); 1000 steps, snapshots every 200.
# Against the 1-rank run, on 2, 3 and 4 ranks:
#  - broken_bonds.csv and the particle, pair and bond probe files byte for byte;
#  - group probe files and timeseries.csv column by column: every column identical (as
#    written) except the energy tallies of timeseries.csv (kinetic_*, potential,
#    contact_elastic, bond_elastic, dissipated, external_work, energy_balance: sums over the
#    ranks, they may differ in the last bits), which agree to 1e-9 relative;
#  - snapshots.h5 and bodies.h5: the same snapshot steps, every dataset and attribute of every
#    snapshot identical (the last one included);
#  - summary.json: particles, bonds_* and contacts equal, ranks = N.
# The comparison must be able to fail: a copy of the 1-rank outputs with one snapshot value
# moved by one ulp, an energy tally moved by 1e-8 relative and one contact count changed is
# compared too, and must be rejected on exactly those three points.
#
# The Python part (deck writer and comparison) is shared with cli_restart_ranks.sh:
#   cli_ranks.sh --py deck SOURCE_DIR OUT_DIR     writes OUT_DIR/deck.toml, head.stl, paddle.stl
#   cli_ranks.sh --py compare REF_DIR RUN_DIR N   compares RUN_DIR (N ranks) with REF_DIR
# Usage: cli_ranks.sh STALKDEM SOURCE_DIR BUILD_DIR "MPIEXEC FLAGS"
set -u
py=/usr/bin/python3

python_part() {
  "$py" - "$@" <<'EOF'
import csv
import json
import math
import pathlib
import sys

# ---- deck --------------------------------------------------------------------------------
def box(lo, hi):
    """12 triangles of an axis-aligned box, outward facing; vertex index 4 ix + 2 iy + iz."""
    v = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return [t for a, b, c, d in quads for t in ((v[a], v[b], v[c]), (v[a], v[c], v[d]))]


def write_stl(path, triangles):
    lines = [f"solid {path.stem}"]
    for t in triangles:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {p[0]!r} {p[1]!r} {p[2]!r}" for p in t]  # repr: exact doubles
        lines += ["    endloop", "  endfacet"]
    path.write_text("\n".join(lines + [f"endsolid {path.stem}", ""]))


EXTRA = '''
[[walls]]
name = "floor"
point = [0, 0, "-2.5 mm"]
normal = [0, 0, 1]
material = "steel"

[[bodies]]                      # hammer head 2 mm beside the beam, swinging into it at 5 m/s
name = "hammer"
material = "steel"
motion = "pivot"
axis_point = [0, "-9 mm", "206 mm"]
axis = [1, 0, 0]
mass = 2.0
moment_of_inertia = 0.08
center_of_mass = ["30 mm", "-9 mm", "6 mm"]
angular_velocity = 25.0
[[bodies.meshes]]
file = "head.stl"

[[bodies]]                      # paddle turning about z next to the beam's far half
name = "paddle"
material = "steel"
motion = "rotation"
axis_point = ["90 mm", "34 mm", 0]
axis = [0, 0, 1]
rpm = 3000
ramp_time = 1e-3
[[bodies.meshes]]
file = "paddle.stl"

[[probes]]                      # beside the hammer, under the impactor (top layer), impactor
name = "particles"
type = "particle"
ids = [128, 405, 435, 100000]
interval = 5e-6

[[probes]]
name = "impact_pair"
type = "pair"
ids = [100000, 405]
interval = 5e-6

[[probes]]                      # bonded neighbours under the impact, touching once broken
name = "beam_pair"
type = "pair"
ids = [405, 406]
interval = 5e-6

[[probes]]
name = "beam"
type = "group"
group = "beam"
interval = 5e-6
'''


def write_deck(src, out):
    out.mkdir(parents=True, exist_ok=True)
    write_stl(out / "head.stl", box((0.020, -0.014, 0.0), (0.040, -0.004, 0.012)))
    write_stl(out / "paddle.stl", box((0.085, 0.0145, 0.0), (0.095, 0.034, 0.012)))
    text = (src / "runs/demo/beam_impact.toml").read_text()
    marker = 'spacing = "4 mm"\n'
    assert text.count(marker) == 1, "runs/demo/beam_impact.toml: lattice spacing line not found"
    text = text.replace(marker, marker + 'group = "beam"\n')
    (out / "deck.toml").write_text(text + EXTRA)


# ---- comparison --------------------------------------------------------------------------
ENERGY = {"kinetic_translational", "kinetic_rotational", "potential", "contact_elastic",
          "bond_elastic", "dissipated", "external_work", "energy_balance"}
ENERGY_RTOL = 1e-9
BYTE_IDENTICAL = ["broken_bonds.csv", "probe_particles.csv", "probe_impact_pair.csv",
                  "probe_beam_pair.csv", "probe_bond_under_impact.csv"]
COLUMNWISE = ["timeseries.csv", "probe_impactor.csv", "probe_beam.csv"]
COUNTS = ["particles", "bonds_formed", "bonds_intact", "bonds_broken", "bonds_broken_tensile",
          "bonds_broken_shear", "bonds_broken_separation", "contacts"]
failures = []


def report(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def rel(x, y):
    return 0.0 if x == y else abs(x - y) / max(abs(x), abs(y))


def csv_differences(ref, run, name):
    """(columns, rows, worst energy-tally relative difference, list of differences)."""
    h1, a = read_csv(ref / name)
    h2, b = read_csv(run / name)
    if h1 != h2 or len(a) != len(b):
        return len(h1), len(a), 0.0, [f"header or row count differs ({len(a)} vs {len(b)} rows)"]
    bad = []
    worst = 0.0
    for c, col in enumerate(h1):
        x = [r[c] for r in a]
        y = [r[c] for r in b]
        if name == "timeseries.csv" and col in ENERGY:
            d = max(rel(float(p), float(q)) for p, q in zip(x, y))
            worst = max(worst, d)
            if d > ENERGY_RTOL:
                bad.append(f"{col} (max rel {d:.3g} > {ENERGY_RTOL:g})")
        elif x != y:
            rows = [i for i in range(len(x)) if x[i] != y[i]]
            try:
                d = max(abs(float(x[i]) - float(y[i])) for i in rows)
                r = max(rel(float(x[i]), float(y[i])) for i in rows)
                size = f"max abs {d:.3g}, max rel {r:.3g}"
            except ValueError:
                size = "text differs"
            bad.append(f"{col} ({len(rows)}/{len(x)} rows from row {rows[0] + 1}; "
                       f"{size}; first {x[rows[0]]} vs {y[rows[0]]})")
    return len(h1), len(a), worst, bad


def compare_csv(ref, run, name, label):
    cols, rows, worst, bad = csv_differences(ref, run, name)
    what = f"{label} {name}: {cols} columns x {rows} rows"
    if name == "timeseries.csv":
        what += f", energy tallies within {worst:.2g} relative, the rest identical"
    else:
        what += " identical"
    report(not bad, what if not bad else f"{label} {name} differs: " + "; ".join(bad))


def h5_contents(path):
    import h5py
    import numpy as np
    groups = {}
    with h5py.File(path, "r") as f:
        for g in sorted(k for k in f if k.startswith("step_")):
            out = {f"@{k}": np.asarray(v) for k, v in f[g].attrs.items()}
            def visit(name, obj):
                if isinstance(obj, h5py.Dataset):
                    out[name] = obj[()]
                for k, v in obj.attrs.items():
                    out[f"{name}@{k}"] = np.asarray(v)
            f[g].visititems(visit)
            groups[g] = out
    return groups


def compare_h5(ref, run, name, label):
    import numpy as np
    a, b = h5_contents(ref / name), h5_contents(run / name)
    if list(a) != list(b) or not a:
        report(False, f"{label} {name}: snapshot steps differ: {list(a)} vs {list(b)}")
        return
    bad = []
    for g in a:
        if sorted(a[g]) != sorted(b[g]):
            bad.append(f"{g}: objects {sorted(set(a[g]) ^ set(b[g]))}")
            continue
        for k, x in a[g].items():
            y = b[g][k]
            if x.dtype != y.dtype or x.shape != y.shape:
                bad.append(f"{g}/{k}: {x.dtype}{x.shape} vs {y.dtype}{y.shape}")
            elif not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
                if x.dtype.kind in "fiu":
                    d = np.abs(x.astype(float) - y.astype(float))
                    n = int(np.count_nonzero(x != y))
                    bad.append(f"{g}/{k}: {n} values differ, max abs {np.nanmax(d):.3g}")
                else:
                    bad.append(f"{g}/{k} differs")
    last = list(a)[-1]
    what = (f"{label} {name}: {len(a)} snapshots ({', '.join(g[5:].lstrip('0') or '0' for g in a)}),"
            f" last one {len(a[last])} datasets and attributes, all identical")
    report(not bad, what if not bad else f"{label} {name} differs: " + "; ".join(bad[:8]))


def compare(ref, run, ranks):
    label = f"np{ranks}:"
    for name in BYTE_IDENTICAL:
        same = (ref / name).read_bytes() == (run / name).read_bytes()
        rows = len((ref / name).read_text().splitlines()) - 1
        if same:
            report(True, f"{label} {name} byte-identical ({rows} rows)")
        else:
            bad = csv_differences(ref, run, name)[3] or ["same values as text, other bytes"]
            report(False, f"{label} {name} not byte-identical: " + "; ".join(bad))
    for name in COLUMNWISE:
        compare_csv(ref, run, name, label)
    for name in ("snapshots.h5", "bodies.h5"):
        compare_h5(ref, run, name, label)
    s1 = json.loads((ref / "summary.json").read_text())
    s2 = json.loads((run / "summary.json").read_text())
    diff = {k: (s1[k], s2[k]) for k in COUNTS if s1[k] != s2[k]}
    report(not diff and s2["ranks"] == ranks,
           f"{label} summary.json counts equal (" + ", ".join(f"{k} {s1[k]}" for k in COUNTS)
           + f"), ranks {s2['ranks']}" + (f"; DIFFER: {diff}" if diff else ""))


def tamper(ref, bad):
    """Three changes the comparison must catch; run.sh copied ref to bad."""
    import h5py
    import numpy as np
    with h5py.File(bad / "snapshots.h5", "r+") as f:
        last = sorted(k for k in f if k.startswith("step_"))[-1]
        pos = f[last + "/position"]
        p = pos[()]
        p[7, 2] = np.nextafter(p[7, 2], np.inf)
        pos[...] = p
    h, rows = read_csv(ref / "timeseries.csv")
    e, c = h.index("bond_elastic"), h.index("contacts")
    rows[50][e] = repr(float(rows[50][e]) * (1 + 1e-8))
    rows[60][c] = str(int(rows[60][c]) + 1)
    with open(bad / "timeseries.csv", "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([h] + rows)


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "deck":
        write_deck(pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]))
    elif cmd == "tamper":
        tamper(pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]))
    elif cmd == "compare":
        compare(pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]), int(sys.argv[4]))
        if failures:
            print(f"{len(failures)} comparison(s) failed")
        sys.exit(1 if failures else 0)
EOF
}

if [ "${1:-}" = "--py" ]; then
  shift
  python_part "$@"
  exit $?
fi

exe="$1"; src="$2"; mpiexec_cmd="$4"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
expect() { if eval "$1"; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }
python_part deck "$src" "$tmp"
expect "[ $? -eq 0 ] && [ -f $tmp/deck.toml ]" "deck with floor, hammer, paddle and probes written"
run=(run "$tmp/deck.toml" --quiet --set simulation.duration=1e-3 --set output.snapshot_interval=2e-4)

start=$SECONDS
"$exe" "${run[@]}" --out "$tmp/np1" > "$tmp/np1.log" 2>&1
expect "[ $? -eq 0 ]" "1 rank: 1000 steps ($((SECONDS - start)) s)"
expect "[ \$(grep -c . $tmp/np1/broken_bonds.csv) -gt 10 ]" \
  "1 rank: the beam fractures ($(($(grep -c . "$tmp/np1/broken_bonds.csv") - 1)) bonds broken)"
"$py" - "$tmp/np1/timeseries.csv" > "$tmp/touch.log" 2>&1 <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
touch = sum(float(r["body_contacts"]) > 0 for r in rows)
hammer = max(abs(float(r["hammer_fz"])) + abs(float(r["hammer_fy"])) for r in rows)
paddle = max(abs(float(r["paddle_fx"])) + abs(float(r["paddle_fy"])) for r in rows)
print(f"bodies touch the beam in {touch}/{len(rows)} rows; peak |F| hammer {hammer:.3g} N, paddle {paddle:.3g} N")
sys.exit(0 if touch > 0 and hammer > 0 and paddle > 0 else 1)
EOF
expect "[ $? -eq 0 ]" "1 rank: $(tail -1 "$tmp/touch.log")"

for n in 2 3 4; do
  start=$SECONDS
  # shellcheck disable=SC2086  # the mpiexec command and its flags are one string, split here
  $mpiexec_cmd -n $n "$exe" "${run[@]}" --out "$tmp/np$n" > "$tmp/np$n.log" 2>&1
  rc=$?
  expect "[ $rc -eq 0 ]" "$n ranks: 1000 steps ($((SECONDS - start)) s)"
  [ $rc -eq 0 ] || { tail -5 "$tmp/np$n.log"; continue; }
  python_part compare "$tmp/np1" "$tmp/np$n" "$n" || fail=1
done

# the comparison must be able to fail
cp -r "$tmp/np1" "$tmp/bad"
python_part tamper "$tmp/np1" "$tmp/bad"
python_part compare "$tmp/np1" "$tmp/bad" 1 > "$tmp/bad.log" 2>&1
rc=$?
if [ $rc -ne 0 ] && [ "$(grep -c '^FAIL' "$tmp/bad.log")" -eq 2 ] \
  && grep -q 'timeseries.csv differs: bond_elastic .*contacts (1/' "$tmp/bad.log" \
  && grep -q 'snapshots.h5 differs: step_0000001000/position: 1 values differ' "$tmp/bad.log"; then
  echo "ok   tampered copy rejected on exactly its three changes:"
  grep '^FAIL' "$tmp/bad.log" | sed 's/^FAIL/       /'
else
  echo "FAIL tampered copy (one ulp in a position, 1e-8 in bond_elastic, one contact count) not rejected as expected:"
  cat "$tmp/bad.log"; fail=1
fi
if [ $fail -eq 0 ]; then echo "cli_ranks ok"; else echo "FAIL: cli_ranks"; exit 1; fi
