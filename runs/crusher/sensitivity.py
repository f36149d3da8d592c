#!/usr/bin/python3
"""Sensitivity of the crusher's feed-to-discharge time to the inputs the paper does not fix.

Each input is set to 0.8 and 1.2 times its baseline, one at a time: the feed speed (1 m/s,
assumed), the rotor speed (1600 rpm, paper), the stalk contact moduli (youngs_modulus of the
three stalk materials, INPUTS.md, and the stalk-steel E* and G* of make_decks' stiff-steel
moduli), every static friction coefficient and every restitution
coefficient (clipped below 1). Each variant is the full crusher deck of make_decks.py with the
stalks cut to their first --stalk-length-mm (200 mm by default: held particles are inert and
only the front of each stalk is in the chamber before the first discharge) and
`[stop] plane = "outlet", delay = 0` (the run ends at the first discharge).

    /usr/bin/python3 runs/crusher/sensitivity.py --out out/crusher_sensitivity --jobs 2 \\
        --stalkdem build/stalkdem

writes OUT/<case>/deck.toml, runs `stalkdem run OUT/<case>/deck.toml --out OUT/<case>` for
every case (--jobs at once; a case whose summary.json exists for the same deck text is
skipped, one with only a checkpoint.h5 continues from it: rerunning resumes), and writes
OUT/sensitivity.md and OUT/sensitivity.json: input, factor, value, feed-to-discharge time
(outlet minus inlet first crossing, summary.json planes) and its change from the baseline.
--dry-run writes the decks only.
"""

import argparse
import concurrent.futures as cf
import hashlib
import json
import os
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "paper"))

import make_decks  # noqa: E402
import runner  # noqa: E402  (default_stalkdem, child_env)

FACTORS = (0.8, 1.2)


def _value_of(name):
    """The input's physical value at a factor, and its label, for the table."""
    m0 = make_decks.scaled_materials(params=make_decks.calibrated_parameters())
    return {
        "feed_speed": (lambda f: 1.0 * f, "feed speed (m/s)"),
        "rpm": (lambda f: 1600.0 * f, "rotor speed (rpm)"),
        "contact_scale": (lambda f: m0["E_lower"] * f,
                          "lower skin contact E (Pa; every stalk E and stalk-steel E*, G* x f)"),
        "friction_scale": (lambda f: m0["mu_skin_steel"] * f,
                           "skin-steel friction (all friction x f)"),
        "restitution_scale": (lambda f: min(m0["e_skin_steel"] * f, make_decks.RESTITUTION_MAX),
                              "skin-steel restitution (all e x f, < 1)"),
    }[name]


# The stalks start just above the release plane (the chamber mouth) with the rotor at speed, and
# the inlet monitor sits on the release plane: the chute transit from the inlet at z = 600 mm
# down to the release plane is rigid transport at the feed speed ([feed] holds every particle
# above the plane), so it is added as (600 - 310) mm / v instead of being simulated. The full
# run (crusher_full.toml) simulates it.
SHORT_ROOT_Z_MM = 320.0
CHUTE_TOP_Z_MM = 600.0


def chute_transit(v):
    """s: rigid transport from the chute top to the release plane at the feed speed v."""
    return (CHUTE_TOP_Z_MM - make_decks.RELEASE_Z_MM) * 1e-3 / v


INPUTS = ("feed_speed", "rpm", "contact_scale", "friction_scale", "restitution_scale")


def cases(factors=FACTORS):
    """[(case name, input, factor, make_decks.deck_text keyword arguments)], baseline first."""
    out = [("baseline", None, 1.0, {})]
    for name in INPUTS:
        for f in factors:
            kw = {"rpm": 1600.0 * f} if name == "rpm" else \
                 {"feed_speed": 1.0 * f} if name == "feed_speed" else {name: f}
            out.append((f"{name}_x{f:g}", name, f, kw))
    return out


def plane_times(summary):
    """(inlet first_time, outlet first_time) of summary.json's planes; None where not reached."""
    planes = summary.get("planes", {})
    get = lambda n: (planes.get(n) or {}).get("first_time")
    return get("inlet"), get("outlet")


def prepare(case_dir, text):
    """Writes the deck; a changed deck invalidates the folder's old outputs. Returns the state:
    'done' (summary.json of this deck), 'restart' (checkpoint.h5 of this deck) or 'new'."""
    os.makedirs(case_dir, exist_ok=True)
    digest = hashlib.sha256(text.encode()).hexdigest()
    stamp = os.path.join(case_dir, "deck.sha256")
    same = os.path.exists(stamp) and open(stamp).read().strip() == digest
    if not same:
        for name in os.listdir(case_dir):  # the old deck's outputs (files only)
            p = os.path.join(case_dir, name)
            if os.path.isfile(p):
                os.remove(p)
        with open(os.path.join(case_dir, "deck.toml"), "w") as f:
            f.write(text)
        with open(stamp, "w") as f:
            f.write(digest + "\n")
        return "new"
    if os.path.exists(os.path.join(case_dir, "summary.json")):
        return "done"
    return "restart" if os.path.exists(os.path.join(case_dir, "checkpoint.h5")) else "new"


def run_case(stalkdem, case_dir, state, ranks, lock):
    cmd = [stalkdem, "run", os.path.join(case_dir, "deck.toml"), "--out", case_dir, "--quiet"]
    if state == "restart":
        cmd += ["--restart", os.path.join(case_dir, "checkpoint.h5")]
    if ranks > 1:
        cmd = ["mpiexec", "--oversubscribe", "-n", str(ranks)] + (
            ["--allow-run-as-root"] if os.geteuid() == 0 else []) + cmd
    t0 = time.time()
    with open(os.path.join(case_dir, "log.txt"), "a") as log:
        rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT,
                            env=runner.child_env()).returncode
    with lock:
        print(f"  {os.path.basename(case_dir)}: exit {rc} after {time.time() - t0:.0f} s",
              flush=True)
    return rc


def collect(out_dir, table, stalk_length_mm):
    rows = []
    base = None
    for name, inp, f, _ in table:
        path = os.path.join(out_dir, name, "summary.json")
        row = {"case": name, "input": inp or "baseline", "factor": f,
               "value": _value_of(inp)[0](f) if inp else None,
               "value_label": _value_of(inp)[1] if inp else "", "inlet_time": None,
               "outlet_time": None, "feed_to_discharge": None, "wall_seconds": None}
        if os.path.exists(path):
            with open(path) as fh:
                s = json.load(fh)
            t_in, t_out = plane_times(s)
            row.update(inlet_time=t_in, outlet_time=t_out, wall_seconds=s.get("wall_seconds"),
                       run_time=s.get("time"))
            v = 1.0 * (f if inp == "feed_speed" else 1.0)
            if t_in is not None and t_out is not None:
                row["simulated_release_to_discharge"] = t_out - t_in
                row["chute_transit"] = chute_transit(v)
                row["feed_to_discharge"] = t_out - t_in + chute_transit(v)
            # The stalks' last particle leaves the feed at t_fed; a discharge after it means the
            # cut stalks ran out: the result is not that of whole stalks.
            t_fed = (SHORT_ROOT_Z_MM - make_decks.RELEASE_Z_MM + stalk_length_mm) * 1e-3 / v
            row["stalks_fed_before_discharge"] = t_out is not None and t_out > t_fed
        if inp is None:
            base = row["feed_to_discharge"]
        rows.append(row)
    for r in rows:
        t = r["feed_to_discharge"]
        r["change_percent"] = (t - base) / base * 100 if (t is not None and base) else None
        r["normalised"] = (r["change_percent"] / ((r["factor"] - 1) * 100)
                           if r["change_percent"] is not None and r["factor"] != 1 else None)
    return rows


def markdown(rows, args):
    fmt = lambda v, spec: "n/a" if v is None else format(v, spec)
    lines = [
        "# Crusher sensitivity: feed-to-discharge time",
        "",
        f"Generated by runs/crusher/sensitivity.py: full crusher decks (make_decks.py) with the "
        f"stalks cut to {args.stalk_length_mm:g} mm from the root, [stop] at the first outlet "
        f"crossing, duration limit {args.duration:g} s. The stalks start 10 mm above the release "
        f"plane (z = 310 mm) with the rotor at speed; feed-to-discharge time = summary.json "
        f"planes outlet first_time - inlet first_time (inlet monitor on the release plane) + "
        f"the chute transit (600 - 310) mm / feed speed, which is rigid transport under [feed]. "
        f"n/a: not reached (or not run yet).",
        "Normalised = (change %) / (factor change %): 1 means proportional, -1 inversely "
        "proportional (the feed time in the 300 mm chute alone scales as 1 / feed speed).",
        "",
        "| input | factor | value | feed-to-discharge (s) | change vs baseline (%) | normalised |",
        "|---|---|---|---|---|---|",
    ]
    short = [r["case"] for r in rows if r.get("stalks_fed_before_discharge")]
    if short:
        lines[-3:-3] = ["", f"**Warning**: in {', '.join(short)} the cut stalks had entered "
                        "completely before the first discharge: rerun with a larger "
                        "--stalk-length-mm."]
    for r in rows:
        val = "" if r["value"] is None else f"{r['value']:.4g} ({r['value_label']})"
        lines.append(f"| {r['input']} | {r['factor']:g} | {val} | "
                     f"{fmt(r['feed_to_discharge'], '.4f')} | {fmt(r['change_percent'], '+.1f')} | "
                     f"{fmt(r['normalised'], '+.2f')} |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/crusher_sensitivity", help="study folder")
    ap.add_argument("--stalkdem", default=runner.default_stalkdem(), help="stalkdem executable")
    ap.add_argument("--jobs", type=int, default=1, help="cases run at once")
    ap.add_argument("--ranks", type=int, default=1, help="MPI ranks per case (mpiexec)")
    ap.add_argument("--stalk-length-mm", type=float, default=200.0,
                    help="stalk length from the root end")
    ap.add_argument("--duration", type=float, default=0.3,
                    help="s, upper limit (the run stops at the first discharge)")
    ap.add_argument("--factors", default="0.8,1.2", help="factors on each input")
    ap.add_argument("--dt-scale", type=float, default=1.0,
                    help="make_decks --dt-scale of every case (default 1: the full deck's dt)")
    ap.add_argument("--only", help="comma-separated case names to run (default all)")
    ap.add_argument("--dry-run", action="store_true", help="write the decks, run nothing")
    args = ap.parse_args()
    factors = tuple(float(v) for v in args.factors.split(","))
    table = cases(factors)
    only = set(args.only.split(",")) if args.only else None
    todo = []
    for name, inp, f, kw in table:
        case_dir = os.path.join(args.out, name)
        os.makedirs(case_dir, exist_ok=True)
        text = make_decks.deck_text("full", stalk_length_mm=args.stalk_length_mm, stop_delay=0.0,
                                    duration=args.duration, dt_scale=args.dt_scale,
                                    root_z_mm=SHORT_ROOT_Z_MM,
                                    inlet_z_mm=make_decks.RELEASE_Z_MM, ramp_time=0.0,
                                    out_dir=case_dir, **kw)
        state = prepare(case_dir, text)
        if state != "done" and (only is None or name in only):
            todo.append((case_dir, state))
    print(f"{len(table)} cases, {len(todo)} to run"
          + (" (dry run)" if args.dry_run else f", {args.jobs} at once"), flush=True)
    failed = 0
    if not args.dry_run and todo:
        lock = threading.Lock()
        with cf.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            futs = [pool.submit(run_case, args.stalkdem, d, s, args.ranks, lock) for d, s in todo]
            failed = sum(1 for fu in futs if fu.result() != 0)
    rows = collect(args.out, table, args.stalk_length_mm)
    with open(os.path.join(args.out, "sensitivity.json"), "w") as f:
        json.dump({"stalk_length_mm": args.stalk_length_mm, "duration": args.duration,
                   "factors": factors, "rows": rows}, f, indent=1)
    text = markdown(rows, args)
    with open(os.path.join(args.out, "sensitivity.md"), "w") as f:
        f.write(text)
    print(text)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
