#!/usr/bin/env bash
# The crusher smoke deck (runs/crusher/crusher_smoke.toml: one 150 mm stalk piece across node 5
# fed at 1 m/s into the hammer crusher at 1600 rpm; make_decks.py) runs end to end on 1 and on 2
# ranks, and the crusher report is written from it:
#  - the deck is the one make_decks.py writes today (a stale committed deck fails);
#  - the stalk is crushed: bonds break, fragments reach the outlet monitor after entering
#    through the inlet monitor, particles are retired past the outflow, and the run stops
#    itself ([stop] plane = "outlet") before its duration;
#  - the feed takes the piece from its start (root end at z = 320 mm, lowest particle centres
#    one radius above it) to the inlet plane (z = 310 mm) at the feed speed: the inlet crossing
#    is at (320 + 2 - 310) mm / 1 m/s = 12 ms (to 2 time steps);
#  - 2 ranks give the same plane times, bond counts and retired mass, bit for bit;
#  - postproc/crusher_report.py writes report.md and crusher_summary.json with the same
#    feed-to-discharge time as summary.json.
# Usage: crusher_smoke.sh STALKDEM SOURCE_DIR BUILD_DIR "MPIEXEC FLAGS"
set -u
exe="$1"; src="$2"; mpiexec_cmd="$4"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
expect() { if eval "$1"; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }

/usr/bin/python3 "$src/runs/crusher/make_decks.py" --which smoke --out "$tmp" > /dev/null
expect "cmp -s '$tmp/crusher_smoke.toml' '$src/runs/crusher/crusher_smoke.toml' || \
        diff <(grep -v geometry '$tmp/crusher_smoke.toml') \
             <(grep -v geometry '$src/runs/crusher/crusher_smoke.toml') > /dev/null" \
  "runs/crusher/crusher_smoke.toml is what make_decks.py writes"
deck="$src/runs/crusher/crusher_smoke.toml"
"$exe" run "$deck" --out "$tmp/np1" --quiet > "$tmp/np1.log" 2>&1
expect "[ $? -eq 0 ]" "1 rank: the smoke run succeeds"
$mpiexec_cmd -n 2 "$exe" run "$deck" --out "$tmp/np2" --quiet > "$tmp/np2.log" 2>&1
expect "[ $? -eq 0 ]" "2 ranks: the smoke run succeeds"
MPLBACKEND=Agg /usr/bin/python3 "$src/postproc/crusher_report.py" "$tmp/np1" --out "$tmp/report" \
  > "$tmp/report.log" 2>&1
expect "[ $? -eq 0 ] && [ -s '$tmp/report/report.md' ]" "crusher_report.py writes report.md"

/usr/bin/python3 - "$tmp" <<'PY' || fail=1
import json, sys
tmp = sys.argv[1]
s1 = json.load(open(tmp + "/np1/summary.json"))
s2 = json.load(open(tmp + "/np2/summary.json"))
rep = json.load(open(tmp + "/report/crusher_summary.json"))
ok = True
def check(cond, what):
    global ok
    print(("ok   " if cond else "FAIL ") + what)
    ok = ok and cond
t_in = s1["planes"]["inlet"]["first_time"]
t_out = s1["planes"]["outlet"]["first_time"]
dt = s1["dt"]
check(s1["bonds_broken"] > 0, "bonds break (%d)" % s1["bonds_broken"])
check(t_in is not None and abs(t_in - 12e-3) <= 2 * dt,
      "inlet crossing at 12 ms from the feed kinematics (%s s)" % t_in)
check(t_out is not None and t_out > t_in, "fragments reach the outlet after the inlet (%s s)" % t_out)
check(s1["outflow"]["retired_particles"] > 0, "particles are retired past the outflow (%d)"
      % s1["outflow"]["retired_particles"])
check(s1["stopped_early"] is True, "[stop] ended the run after the outlet crossing")
for key in ("bonds_broken", "bonds_intact", "bonds_discharged", "steps", "time"):
    check(s1[key] == s2[key], "2 ranks: %s equal (%s)" % (key, s1[key]))
check(s1["planes"] == s2["planes"] and s1["outflow"] == s2["outflow"] and s1["feed"] == s2["feed"],
      "2 ranks: planes, outflow and feed entries bit for bit")
print("info 2 ranks: %d repartitions (time-based load balance)" % s2["repartitions"])
ftd = rep.get("feed_to_discharge", {}).get("feed_to_discharge")
check(ftd is not None and abs(ftd - (t_out - t_in)) < 1e-12,
      "the report's feed-to-discharge time is outlet - inlet (%s s)" % ftd)
sys.exit(0 if ok else 1)
PY
[ $fail -eq 0 ] || { tail -20 "$tmp/np1.log" "$tmp/np2.log" "$tmp/report.log"; }
exit $fail
