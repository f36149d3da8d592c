#!/usr/bin/env bash
# The decks of runs/fixtures/ are valid and run: each is checked, then run for a few hundred
# steps; the per-body columns appear in timeseries.csv, a pivot's mass data come from its mesh
# (density), and the crusher's free hammers follow the ramped rotor.
set -u
exe="$1"; src="$2"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
expect() { if eval "$1"; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }

for deck in impact_pendulum bending_three_point crusher_free_hammers; do
  "$exe" check "$src/runs/fixtures/$deck.toml" > "$tmp/$deck.check" 2>&1
  expect "[ $? -eq 0 ]" "$deck: check passes"
  extra=()
  # the crusher deck starts at speed; spin it up here for the analytic hammer check below
  [ "$deck" = crusher_free_hammers ] && extra=(--set bodies.1.ramp_time=0.05)
  "$exe" run "$src/runs/fixtures/$deck.toml" --out "$tmp/$deck" --quiet \
    --set simulation.duration=3e-4 --set output.timeseries_interval=1e-4 "${extra[@]}" \
    > "$tmp/$deck.log" 2>&1
  expect "[ $? -eq 0 ]" "$deck: a short run succeeds"
done
expect "grep -q 'hammer: 28 triangles, pivot, mass 2.18623 kg, I about axis 0.249533 kg m^2' $tmp/impact_pendulum.check" \
  "impact hammer mass data from the mesh (runs/geometry/README.md values)"
head -1 "$tmp/bending_three_point/timeseries.csv" | tr ',' '\n' > "$tmp/cols"
for c in press_fz press_dz support_left_fz support_right_fz press_work_on_particles; do
  expect "grep -qx $c $tmp/cols" "bending timeseries has column $c"
done
# press displacement after 3e-4 s at 0.5 m/s: -0.15 mm
/usr/bin/python3 - "$tmp" <<'PY' || fail=1
import csv, math, sys
tmp = sys.argv[1]
rows = list(csv.DictReader(open(tmp + "/bending_three_point/timeseries.csv")))
dz = float(rows[-1]["press_dz"])
ok = abs(dz - (-0.5 * 3e-4)) < 1e-12
print(("ok  " if ok else "FAIL") + " press_dz %.6e m after 3e-4 s at -0.5 m/s" % dz)
rows = list(csv.DictReader(open(tmp + "/crusher_free_hammers/timeseries.csv")))
r = rows[-1]
t = float(r["time"])
w = 1600 * 2 * math.pi / 60 * t / 0.05           # ramped rotor speed
ok2 = abs(float(r["rotor_omega"]) - w) < 1e-9 * w
print(("ok  " if ok2 else "FAIL") + " rotor omega %.9g rad/s vs ramp %.9g" % (float(r["rotor_omega"]), w))
# A free hammer on a pin of a spinning-up rotor first swings backwards: Newton-Euler about the
# pin with the pin's tangential acceleration alpha R gives phi'' = -(m d R / I_P) alpha while the
# hammer hangs radially (runs/geometry/README.md: m = 0.416337 kg, d = 47.5144 mm,
# R = 175 mm, I_P = 0.00169841 kg m^2). Hammer 1 sits on the 90 deg pin, where gravity exerts
# no torque on the radial arm; early on the centrifugal torque is negligible (angle ~ 5e-4 rad).
ratio = 0.416337 * 0.0475144 * 0.175 / 0.00169841
got = float(r["hammer01_omega"]) / float(r["rotor_omega"])
lag = abs(got + ratio) < 5e-3 * ratio
print(("ok  " if lag else "FAIL") + " free hammer omega / rotor omega %.5f vs -m d R / I_P = %.5f" % (got, -ratio))
sys.exit(0 if ok and ok2 and lag else 1)
PY
[ $fail -eq 0 ] && echo "all fixture decks ok" || { echo "FAIL: fixture decks"; exit 1; }
