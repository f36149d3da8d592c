#!/usr/bin/env bash
# `stalkdem run` on the demo deck (a few seconds) writes every documented output
# (runs/README.md, "What a run writes"), consistent with each other, and the beam fractures:
#  - summary.json: valid JSON; 481 particles, 2500 steps, 4160 bonds formed (counts derived in
#    check_counts.sh), bonds_broken > 0, broken = sum over modes, intact + broken = formed;
#  - timeseries.csv: the documented columns, a row every 1e-5 s (251 rows), finite values,
#    last row's bond counts equal to summary.json's;
#  - broken_bonds.csv: one row per broken bond with a mode name (tensile, shear,
#    separation), per-mode counts equal to summary.json's, ids of lattice particles, a < b;
#  - snapshots.h5 (HDF5 signature) and snapshots.xdmf (well-formed XML pointing into the .h5,
#    one temporal grid per snapshot: 2.5e-3 / 2.5e-4 + 1 = 11);
#  - probe_impactor.csv (every step: 2501 rows, mean z velocity = prescribed -40 m/s) and
#    probe_bond_under_impact.csv.
# Usage: run_outputs.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$src/runs/demo/beam_impact.toml" "$tmp/deck.toml"
out="$tmp/out"

if ! "$exe" run "$tmp/deck.toml" --out "$out" --quiet >"$tmp/stdout" 2>"$tmp/stderr"; then
    echo "FAIL: run exited non-zero"
    cat "$tmp/stderr"
    exit 1
fi
cat "$tmp/stdout"

/usr/bin/python3 - "$out" <<'EOF'
import csv, json, math, os, sys
import xml.etree.ElementTree as ET

out = sys.argv[1]
failures = []
def expect(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)

def rows(name):
    with open(os.path.join(out, name), newline="") as f:
        r = list(csv.reader(f))
    return r[0], r[1:]

# summary.json
with open(os.path.join(out, "summary.json")) as f:
    s = json.load(f)
expect(s["particles"] == 481, "summary particles %r == 481" % s["particles"])
expect(s["steps"] == 2500, "summary steps %r == 2500" % s["steps"])
expect(math.isclose(s["time"], 2.5e-3, rel_tol=1e-9), "summary time %r == 2.5e-3 s" % s["time"])
expect(s["bonds_formed"] == 4160, "summary bonds_formed %r == 4160" % s["bonds_formed"])
expect(s["bonds_broken"] > 0, "the demo fractures: bonds_broken %r > 0" % s["bonds_broken"])
modes = ("tensile", "shear", "separation")
expect(s["bonds_broken"] == sum(s["bonds_broken_" + m] for m in modes),
       "bonds_broken equals the sum over modes")
expect(s["bonds_intact"] + s["bonds_broken"] == s["bonds_formed"], "intact + broken == formed")
expect(0 < s["dt_fraction_of_critical"] <= 0.4, "dt fraction %r in (0, 0.4]" % s["dt_fraction_of_critical"])
for k in ("stalkdem_version", "deck", "ranks", "dt", "dt_rayleigh", "dt_bond", "contacts",
          "neighbor_builds", "wall_seconds", "particle_steps_per_second",
          "particle_steps_per_second_per_core", "energy"):
    expect(k in s, "summary.json has '%s'" % k)

# timeseries.csv
head, data = rows("timeseries.csv")
want = ["time", "step", "kinetic_translational", "kinetic_rotational", "potential",
        "contact_elastic", "bond_elastic", "dissipated", "external_work", "energy_balance",
        "contacts", "bonds_intact", "bonds_broken", "body_contacts"]
expect(head == want, "timeseries.csv columns %s" % ",".join(head))
expect(len(data) == 251, "timeseries.csv has %d rows, want 251 (every 1e-5 s)" % len(data))
vals = [[float(x) for x in r] for r in data]
expect(all(math.isfinite(x) for r in vals for x in r), "timeseries values are finite")
expect(all(b[0] > a[0] for a, b in zip(vals, vals[1:])), "timeseries time increases")
if head == want and vals:
    last = dict(zip(head, vals[-1]))
    expect(last["bonds_broken"] == s["bonds_broken"] and last["bonds_intact"] == s["bonds_intact"],
           "last timeseries row's bond counts match summary.json")

# broken_bonds.csv
head, data = rows("broken_bonds.csv")
want = ["time", "x", "y", "z", "id_a", "id_b", "mode", "sigma_max", "tau_max"]
expect(head == want, "broken_bonds.csv columns %s" % ",".join(head))
expect(len(data) == s["bonds_broken"], "broken_bonds.csv has %d rows == bonds_broken" % len(data))
if head == want:
    expect(all(r[6] in modes for r in data), "every broken bond has a mode name")
    for m in modes:
        n = sum(r[6] == m for r in data)
        expect(n == s["bonds_broken_" + m], "%d '%s' rows == summary" % (n, m))
    expect(all(1 <= int(r[4]) < int(r[5]) <= 480 for r in data), "broken bonds join lattice ids a < b")
    expect(all(0 < float(r[0]) <= 2.5e-3 for r in data), "break times inside the run")

# snapshots
with open(os.path.join(out, "snapshots.h5"), "rb") as f:
    expect(f.read(8) == b"\x89HDF\r\n\x1a\n", "snapshots.h5 is an HDF5 file")
root = ET.parse(os.path.join(out, "snapshots.xdmf")).getroot()
temporal = [g for g in root.iter("Grid") if g.get("CollectionType") == "Temporal"]
steps = list(temporal[0]) if temporal else []
steps = [g for g in steps if g.tag == "Grid"]
expect(len(steps) == 11, "snapshots.xdmf has %d snapshots, want 11" % len(steps))
refs = [d.text.strip() for d in root.iter("DataItem") if d.get("Format") == "HDF"]
expect(refs and all(r.startswith("snapshots.h5:/") for r in refs), "xdmf data items point into snapshots.h5")

# probes
head, data = rows("probe_impactor.csv")
expect(len(data) == 2501, "probe_impactor.csv has %d rows, want 2501 (every step)" % len(data))
if "mean_vel_z" in head:
    vz = [float(r[head.index("mean_vel_z")]) for r in data]
    expect(all(abs(v + 40) < 1e-9 for v in vz), "impactor moves at the prescribed -40 m/s")
else:
    expect(False, "probe_impactor.csv has a mean_vel_z column")
head, data = rows("probe_bond_under_impact.csv")
expect(head[:4] == ["time", "step", "intact", "distance"] and len(data) > 0,
       "probe_bond_under_impact.csv has a header and %d rows" % len(data))

if failures:
    sys.exit("FAIL: %d check(s)" % len(failures))
EOF
