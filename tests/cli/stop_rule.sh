#!/usr/bin/env bash
# The deck's [stop] rule (runs/README.md, "[stop]"): a weakly bonded 4 x 4 x 3 lattice of 2 mm
# spheres on the compression anvil, crushed by the upper plate moving down at 1 m/s. The
# press load (press_fz, the particles' force on the plate along +z) rises to a peak of about
# 60 N when the plate has travelled ~1.8 mm into the lattice, then falls to ~0 once the bonds
# have broken and the particles have been squeezed out. With
#   [stop] body = "press", direction = [0, 0, 1], min_peak = 20 N, fraction = 0.3,
#          hold_time = 2e-4 s (10 steps)
# the run must end early:
#  - summary.json: stopped_early == true, steps < the deck's 900, steps == the last
#    timeseries row's step;
#  - timeseries.csv (a row every step): the peak of press_fz exceeds min_peak; the rows of
#    the last hold_time are all below fraction * peak; the step it stopped at is the first
#    step (+-1 for the rounding of time differences) at which the rule, re-applied here to the
#    recorded loads, is met.
# The same deck without [stop] runs all 900 steps with stopped_early == false.
# Then the plane form, [stop] plane = "gate", delay = D: one particle moving at v = 1 m/s
# without gravity crosses the monitor z = 1.005 mm at step s_c = 101 (its centre is at s dt v);
# the run must stop at the first step at or past s_c dt + D, s_stop = 135 for D = 0.335 ms
# (33 steps, so the crossing is looked up only every 33 steps), and so must a restart from a
# checkpoint written at step 134, between the crossing and the stop (a restart looks the
# crossing up at once: the next multiple of 33 steps, 165, would be too late).
# Then the first-fracture form, [stop] first_fracture_drop = 0.1, min_peak = 10 N,
# hold_time = 1e-4 s, on the lattice with a time-series row every 3 steps: the run must stop
# at the first step at or past (the time of the first row where the load is 10 % below its
# running maximum with bonds broken since) + hold_time; its rows up to there must be the
# whole run's, bit for bit, so postproc's observables.first_fracture_samples finds the same
# peak and drop rows in both (and finds a fracture: the check is not vacuous).
# Usage: stop_rule.sh STALKDEM SOURCE_DIR
set -eu
exe="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

cat >"$tmp/base.toml" <<EOF
title = "stop rule: a bonded lattice crushed between the compression plates"

[simulation]
dt = 2e-5                # s: 0.31 of the critical step (bonds)
duration = 1.8e-2        # 900 steps; the plate touches the lattice after 13 ms
gravity = [0, 0, -9.81]
skin = "0.5 mm"

[output]
snapshot_interval = 0
timeseries_interval = 2e-5   # every step, so the recorded peak is the rule's peak
progress_interval = 100

[[materials]]
name = "tissue"
youngs_modulus = 1e7
poisson_ratio = 0.3
density = 1000

[[materials]]
name = "steel"
youngs_modulus = 2e11
poisson_ratio = 0.3
density = 7850

[[interactions]]
materials = ["tissue", "tissue"]
restitution = 0.3
friction = 0.1

[[interactions]]
materials = ["tissue", "steel"]
restitution = 0.3
friction = 0.1

[bonding]
time = 0.0
contact_radius = "2.2 mm"
contact_radius_after = "2 mm"

[[bonds]]                 # weak bonds: the lattice crushes
materials = ["tissue", "tissue"]
normal_stiffness = 1e9
shear_stiffness = 1e8
critical_normal_stress = 1e5
critical_shear_stress = 1e5
disk_radius = "1 mm"

[[lattice]]               # 16 x 16 x 12 mm, resting on the anvil (top face z = 0)
material = "tissue"
radius = "2 mm"
origin = ["-6 mm", "-6 mm", "2 mm"]
counts = [4, 4, 3]
spacing = "4 mm"
jitter = "0.05 mm"
seed = 3

[[bodies]]
name = "anvil"
material = "steel"
[[bodies.meshes]]
file = "$src/runs/geometry/compression_lower.stl"
unit = "mm"

[[bodies]]                # bottom face at z = 25 mm
name = "press"
material = "steel"
motion = "translation"
velocity = [0, 0, -1]
[[bodies.meshes]]
file = "$src/runs/geometry/compression_upper.stl"
unit = "mm"
EOF

cp "$tmp/base.toml" "$tmp/stop.toml"
cat >>"$tmp/stop.toml" <<EOF

[stop]
body = "press"
direction = [0, 0, 1]
min_peak = 20          # N
fraction = 0.3
hold_time = 2e-4       # s
EOF

run() {
    local deck="$1" out="$2"
    if ! "$exe" run "$deck" --out "$out" --quiet >"$out.stdout" 2>"$out.stderr"; then
        echo "FAIL: stalkdem run $(basename "$deck") exited non-zero"
        cat "$out.stderr"
        exit 1
    fi
}
run "$tmp/stop.toml" "$tmp/out_stop"
run "$tmp/base.toml" "$tmp/out_full"

/usr/bin/python3 - "$tmp/out_stop" "$tmp/out_full" <<'EOF'
import csv, json, os, sys

stop_dir, full_dir = sys.argv[1], sys.argv[2]
FULL_STEPS, MIN_PEAK, FRACTION, HOLD, DT = 900, 20.0, 0.3, 2e-4, 2e-5
failures = []
def expect(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)

def load(d):
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(d, "timeseries.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    return s, rows

s, rows = load(stop_dir)
expect(s.get("stopped_early") is True, "with [stop]: stopped_early %r is true" % s.get("stopped_early"))
expect(0 < s["steps"] < FULL_STEPS, "with [stop]: steps %r < %d" % (s["steps"], FULL_STEPS))
last_step = int(rows[-1]["step"])
expect(last_step == s["steps"], "last timeseries step %d == summary steps %d" % (last_step, s["steps"]))
t = [float(r["time"]) for r in rows]
f = [float(r["press_fz"]) for r in rows]
peak = max(f)
expect(peak > MIN_PEAK, "peak press_fz %.4g N > min_peak %g N" % (peak, MIN_PEAK))
window = [x for x, tt in zip(f, t) if tt >= t[-1] - HOLD + 0.5 * DT]
expect(len(window) >= HOLD / DT - 1, "%d rows in the last hold_time" % len(window))
expect(all(x < FRACTION * peak for x in window),
       "last %d rows (%.4g .. %.4g N) below fraction * peak = %.4g N"
       % (len(window), min(window), max(window), FRACTION * peak))
# The rule re-applied to the recorded loads: armed once the running peak exceeds min_peak,
# met when the load has stayed below fraction * running peak for hold_time.
expected, run_peak, since = None, 0.0, None
for tt, x, r in zip(t, f, rows):
    run_peak = max(run_peak, x)
    if run_peak < MIN_PEAK or x >= FRACTION * run_peak:
        since = None
        continue
    since = tt if since is None else since
    if tt - since >= HOLD * (1 - 1e-9):
        expected = int(r["step"])
        break
expect(expected is not None and abs(s["steps"] - expected) <= 1,
       "stopped at step %r, the rule applied here gives %r (+-1)" % (s["steps"], expected))

s, rows = load(full_dir)
expect(s.get("stopped_early") is False, "without [stop]: stopped_early %r is false" % s.get("stopped_early"))
expect(s["steps"] == FULL_STEPS, "without [stop]: steps %r == %d" % (s["steps"], FULL_STEPS))
expect(int(rows[-1]["step"]) == FULL_STEPS, "without [stop]: last row at step %s" % rows[-1]["step"])
if failures:
    sys.exit("FAIL: %d check(s) failed" % len(failures))
print("stop_rule: all checks passed")
EOF

cat >"$tmp/plane.toml" <<EOF
title = "stop rule: a plane's first crossing plus a delay"

[simulation]
dt = 1e-5
steps = 400
gravity = [0, 0, 0]

[output]
snapshot_interval = 0
timeseries_interval = 1e-5
checkpoint_steps = 134
checkpoint_at_end = false

[[materials]]
name = "tissue"
youngs_modulus = 1e7
poisson_ratio = 0.3
density = 1000

[[interactions]]
materials = ["tissue", "tissue"]
restitution = 0.3
friction = 0.1

[[particle]]
material = "tissue"
radius = "2 mm"
position = [0, 0, 0]
velocity = [0, 0, 1]

[[planes]]
name = "gate"
point = [0, 0, "1.005 mm"]
normal = [0, 0, 1]

[stop]
plane = "gate"
delay = 3.35e-4
EOF
run "$tmp/plane.toml" "$tmp/out_plane"
cp -r "$tmp/out_plane" "$tmp/out_plane_restart"
if ! "$exe" run "$tmp/plane.toml" --out "$tmp/out_plane_restart" --quiet \
    --restart "$tmp/out_plane_restart/checkpoint.h5" >"$tmp/restart.stdout" 2>"$tmp/restart.stderr"; then
    echo "FAIL: the restart from step 134 exited non-zero"
    cat "$tmp/restart.stderr"
    exit 1
fi

/usr/bin/python3 - "$tmp/out_plane" "$tmp/out_plane_restart" <<'EOF'
import json, math, os, sys

DT, V, Z_GATE, DELAY = 1e-5, 1.0, 1.005e-3, 3.35e-4
s_cross = math.floor(Z_GATE / (V * DT)) + 1           # first step with the centre past the plane
s_stop = math.ceil((s_cross * DT + DELAY) / DT - 1e-9)  # first step at or past crossing + delay
failures = []
for label, d in (("plane", sys.argv[1]), ("plane, restarted at step 134", sys.argv[2])):
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    first = s["planes"]["gate"]["first_time"]
    # summary "steps" counts the steps of this invocation; "time" is where the run ended
    ok = (s.get("stopped_early") is True and abs(s["time"] - s_stop * DT) < 0.5 * DT
          and abs(first - s_cross * DT) < 1e-12)
    print(("ok   " if ok else "FAIL ") + "%s: stopped at t = %r s (expected step %d, %.6g s), "
          "first crossing %r s (expected %.6g)"
          % (label, s["time"], s_stop, s_stop * DT, first, s_cross * DT))
    if not ok:
        failures.append(label)
if failures:
    sys.exit("FAIL: %d check(s) failed" % len(failures))
print("stop_rule, plane: all checks passed")
EOF

sed 's/^timeseries_interval = 2e-5 .*/timeseries_interval = 6e-5   # every 3 steps/' \
    "$tmp/base.toml" >"$tmp/rows3.toml"
cp "$tmp/rows3.toml" "$tmp/fracture.toml"
cat >>"$tmp/fracture.toml" <<EOF

[stop]
body = "press"
direction = [0, 0, 1]
min_peak = 10              # N
first_fracture_drop = 0.1
hold_time = 1e-4           # s: 5 steps
EOF
run "$tmp/fracture.toml" "$tmp/out_fracture"
run "$tmp/rows3.toml" "$tmp/out_rows3"

/usr/bin/python3 - "$tmp/out_fracture" "$tmp/out_rows3" "$src/postproc" <<'EOF'
import csv, json, math, os, sys
sys.path.insert(0, sys.argv[3])
import observables

DT, HOLD = 2e-5, 1e-4
failures = []
def expect(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)

def rows(d):
    with open(os.path.join(d, "timeseries.csv"), newline="") as f:
        return list(csv.reader(f))

stopped, whole = rows(sys.argv[1]), rows(sys.argv[2])
with open(os.path.join(sys.argv[1], "summary.json")) as f:
    s = json.load(f)
head = whole[0]
col = {name: head.index(name) for name in ("time", "step", "press_fz", "bonds_broken")}
def samples(r):
    return observables.first_fracture_samples(
        [float(x[col["press_fz"]]) for x in r[1:]], drop=0.1, arm=10.0,
        bonds_broken=[float(x[col["bonds_broken"]]) for x in r[1:]])

peak, dropped = samples(whole)
expect(dropped is not None, "the whole run has a first fracture (peak row %r, drop row %r)"
       % (peak, dropped))
if dropped is not None:
    t_drop = float(whole[1 + dropped][col["time"]])
    expected = math.ceil((t_drop + HOLD) / DT - 1e-9)
    expect(s.get("stopped_early") is True and s["steps"] == expected,
           "stopped at step %r (stopped_early %r), expected %d: the first step at or past the "
           "drop row's %.6g s + %g s" % (s["steps"], s.get("stopped_early"), expected, t_drop,
                                          HOLD))
    n = len(stopped) - 1  # the last row is the stop step's, forced
    expect(n > 1 + dropped and stopped[:n] == whole[:n],
           "the %d rows before the stop are the whole run's, bit for bit" % (n - 1))
    expect(samples(stopped) == (peak, dropped),
           "first_fracture_samples: stopped run %r, whole run %r"
           % (samples(stopped), (peak, dropped)))
if failures:
    sys.exit("FAIL: %d check(s) failed" % len(failures))
print("stop_rule, first fracture: all checks passed")
EOF
