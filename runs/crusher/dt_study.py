#!/usr/bin/python3
"""Time-step study of the crusher: the smoke deck at its time step dt and at dt / 2.

    /usr/bin/python3 runs/crusher/dt_study.py --out out/crusher_dt_study --jobs 2 \\
        --stalkdem build/stalkdem

Both runs are make_decks.py's smoke deck (one 150 mm piece across node 5 fed at 1 m/s into the rotor
at 1600 rpm, outlet monitor at the chamber bottom, z = -300 mm) with --dt-scale S and S / 2
(S = --base-dt-scale, default 1: the full deck's absolute step). Both run to the same end time
(--duration, no [stop]), so that their fragments are compared at the same instant. Compared:

  - the feed-to-discharge time (summary.json planes: outlet first_time - inlet first_time;
    the smoke deck's inlet plane is the chamber mouth, z = 310 mm);
  - the mass-weighted fragment size distribution of the last snapshot
    (postproc/crusher_report.py fragments() and size_distribution()) of the fragments fed into
    the chamber (centroid below the release plane: the piece still held in the chute would
    dominate the mass otherwise), by its d50 and the fraction passing each sieve length.

PASS when the time differs by at most --time-tol (5 %) and d50 by at most --d50-tol (10 %)
between dt and dt / 2; the passing fractions are reported, not judged. The first discharge of
a chaotic fragment cloud is a first-passage event: a few per cent of scatter between two time
steps is expected even when the step is small enough; a larger difference, or a different
fragment size, means the step is too coarse. Writes OUT/dt_study.md and OUT/dt_study.json;
run folders OUT/dt_x<S>/ (reused like sensitivity.py's: rerunning resumes).
"""

import argparse
import concurrent.futures as cf
import importlib.util
import json
import os
import sys
import threading

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))

import make_decks  # noqa: E402
import cli_args  # noqa: E402
import runner  # noqa: E402  (runs/paper, put on the path by make_decks)


def _load_sibling(name):
    """This folder's module `name` by its file (runs/paper has a sensitivity.py too)."""
    spec = importlib.util.spec_from_file_location(f"crusher_{name}",
                                                  os.path.join(HERE, f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


sensitivity = _load_sibling("sensitivity")  # prepare, run_case, plane_times

RELEASE_Z_M = 1e-3 * make_decks.RELEASE_Z_MM  # [feed] release plane, the chamber mouth
SMOKE_OUTLET_Z_M = 1e-3 * make_decks.KINDS["smoke"]["outlet_z_mm"]


def reduce_run(run_dir, lengths_mm):
    import crusher_report  # noqa: E402  (h5py, scipy, matplotlib: only needed here)

    with open(os.path.join(run_dir, "summary.json")) as f:
        s = json.load(f)
    t_in, t_out = sensitivity.plane_times(s)
    frags = crusher_report.fragments(run_dir, outlet_z=SMOKE_OUTLET_Z_M)
    fed = [fr for fr in frags["fragments"] if fr["centroid"][2] < RELEASE_Z_M]
    dist_fed = crusher_report.size_distribution(fed, lengths_mm)["all"]
    dist_all = crusher_report.size_distribution(frags, lengths_mm)["all"]
    return {
        "dt": s.get("dt"), "dt_fraction_of_critical": s.get("dt_fraction_of_critical"),
        "time": s.get("time"), "wall_seconds": s.get("wall_seconds"),
        "bonds_broken": s.get("bonds_broken"), "inlet_time": t_in, "outlet_time": t_out,
        "feed_to_discharge": (t_out - t_in) if (t_in is not None and t_out is not None) else None,
        "snapshot_time": frags["time"], "fragments_fed": len(fed),
        "fed_mass": sum(fr["mass"] for fr in fed),
        "d50_mm_fed": dist_fed.get("d50_mm"), "passing_fed": dist_fed.get("passing"),
        "d50_mm_all": dist_all.get("d50_mm"), "passing_all": dist_all.get("passing"),
    }


def ensemble_mean(runs):
    """The members' mean of every number (None where a member has none), their standard
    deviations as <key>_sd, and the members themselves."""
    if len(runs) == 1:
        return dict(runs[0], members=runs)
    out = {"members": runs}
    for key, v0 in runs[0].items():
        vals = [r[key] for r in runs]
        if isinstance(v0, list):
            ok = all(isinstance(v, list) for v in vals)
            out[key] = [sum(c) / len(c) for c in zip(*vals)] if ok else None
        elif isinstance(v0, (int, float)) and all(isinstance(v, (int, float)) for v in vals):
            m = sum(vals) / len(vals)
            out[key] = m
            out[key + "_sd"] = (sum((v - m) ** 2 for v in vals) / (len(vals) - 1)) ** 0.5
        else:
            out[key] = None
    return out


def paired_differences(coarse, fine, key):
    """Member by member (same feed position, the two steps): the relative differences (%),
    their mean and its standard error. Pairing removes the scatter the feed position causes
    and leaves what the time step changes (plus the chaos it seeds)."""
    diffs = [rel(c[key], f[key]) for c, f in zip(coarse, fine)]
    diffs = [d for d in diffs if d is not None]
    if not diffs:
        return {"differences": [], "mean": None, "se": None}
    m = sum(diffs) / len(diffs)
    se = ((sum((d - m) ** 2 for d in diffs) / (len(diffs) - 1)) ** 0.5 / len(diffs) ** 0.5
          if len(diffs) > 1 else None)
    return {"differences": diffs, "mean": m, "se": se}


def rel(a, b):
    return None if (a is None or b is None or b == 0) else (a - b) / b * 100.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/crusher_dt_study", help="study folder")
    ap.add_argument("--stalkdem", default=runner.default_stalkdem(), help="stalkdem executable")
    ap.add_argument("--jobs", type=cli_args.at_least(1), default=1,
                    help="runs at once (1 or 2)")
    ap.add_argument("--base-dt-scale", type=cli_args.above(0.0), default=1.0,
                    help="make_decks --dt-scale of the coarse run; the fine run has half")
    ap.add_argument("--duration", type=cli_args.above(0.0), default=0.12,
                    help="s, both runs")
    ap.add_argument("--time-tol", type=cli_args.above(0.0), default=5.0,
                    help="%% on feed-to-discharge time")
    ap.add_argument("--d50-tol", type=cli_args.above(0.0), default=10.0,
                    help="%% on the fed fragments' d50")
    ap.add_argument("--lengths-mm", default="5,10,20,50,100",
                    help="sieve lengths (mm), comma separated")
    ap.add_argument("--members", type=cli_args.at_least(1), default=1,
                    help="ensemble members per time step: member k feeds the piece at x = "
                         "60 + k * --shift-mm; the means are compared (default 1: one pair)")
    ap.add_argument("--shift-mm", type=cli_args.at_least(0.0, float), default=2.0,
                    help="mm between the members' feed positions")
    args = ap.parse_args()
    lengths = [float(v) for v in args.lengths_mm.split(",")]
    scales = (args.base_dt_scale, args.base_dt_scale / 2)
    x0 = make_decks.KINDS["smoke"]["stalk_x_mm"][0]
    dirs, todo = {sc: [] for sc in scales}, []
    for sc in scales:
        for k in range(args.members):
            # Member 0 is the single pair's folder, so that one pair stays reusable.
            d = os.path.join(args.out, f"dt_x{sc:g}" + (f"_m{k}" if k else ""))
            os.makedirs(d, exist_ok=True)
            text = make_decks.deck_text("smoke", dt_scale=sc, duration=args.duration,
                                        stop_delay=-1, out_dir=d,
                                        stalk_x_mm=(x0 + k * args.shift_mm,))
            state = sensitivity.prepare(d, text)
            dirs[sc].append(d)
            if state != "done":
                todo.append((d, state))
    lock = threading.Lock()
    with cf.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rcs = list(pool.map(lambda t: sensitivity.run_case(args.stalkdem, t[0], t[1], 1, lock),
                            todo))
    if any(rcs):
        print("a run failed: see log.txt in its folder", file=sys.stderr)
        return 1
    members = {sc: [reduce_run(d, lengths) for d in dirs[sc]] for sc in scales}
    coarse, fine = (ensemble_mean(members[sc]) for sc in scales)
    d_time = rel(coarse["feed_to_discharge"], fine["feed_to_discharge"])
    d_d50 = rel(coarse["d50_mm_fed"], fine["d50_mm_fed"])
    paired = {key: paired_differences(members[scales[0]], members[scales[1]], key)
              for key in ("feed_to_discharge", "d50_mm_fed", "bonds_broken")}
    ok_time = d_time is not None and abs(d_time) <= args.time_tol
    ok_d50 = d_d50 is not None and abs(d_d50) <= args.d50_tol
    verdict = "PASS" if (ok_time and ok_d50) else "FAIL"
    result = {"scales": scales, "members": args.members, "shift_mm": args.shift_mm,
              "coarse": coarse, "fine": fine,
              "feed_to_discharge_diff_percent": d_time, "d50_diff_percent": d_d50,
              "paired_percent": paired, "time_tol_percent": args.time_tol, "d50_tol_percent": args.d50_tol,
              "lengths_mm": lengths, "verdict": verdict}
    with open(os.path.join(args.out, "dt_study.json"), "w") as f:
        json.dump(result, f, indent=1)

    f3 = lambda v, spec=".4g": "n/a" if v is None else format(v, spec)

    def pm(d, key, spec=".4g"):
        sd = d.get(key + "_sd")
        return f3(d[key], spec) + ("" if sd is None else f" +/- {f3(sd, spec)}")
    lines = [
        "# Crusher time-step study (smoke deck)",
        "",
        f"runs/crusher/dt_study.py: smoke deck at --dt-scale {scales[0]:g} and {scales[1]:g}, "
        f"both to t = {args.duration:g} s, {args.members} member(s) each (piece fed at x = "
        f"{x0:g} + k * {args.shift_mm:g} mm; means, +/- the members' SD). "
        "Fragments: last snapshot, those fed into the chamber "
        f"(centroid below z = {RELEASE_Z_M * 1e3:g} mm), mass-weighted. Tolerances: "
        f"feed-to-discharge time {args.time_tol:g} %, d50 {args.d50_tol:g} %.",
        "",
        "| quantity | dt | dt / 2 | difference (%) |",
        "|---|---|---|---|",
        f"| dt (s) | {f3(coarse['dt'])} | {f3(fine['dt'])} | |",
        f"| dt / critical | {f3(coarse['dt_fraction_of_critical'], '.3f')} | "
        f"{f3(fine['dt_fraction_of_critical'], '.3f')} | |",
        f"| feed-to-discharge (s) | {pm(coarse, 'feed_to_discharge')} | "
        f"{pm(fine, 'feed_to_discharge')} | {f3(d_time, '+.1f')} |",
        f"| fed fragments | {pm(coarse, 'fragments_fed', '.3g')} | "
        f"{pm(fine, 'fragments_fed', '.3g')} | |",
        f"| fed mass (g) | {coarse['fed_mass'] * 1e3:.2f} | {fine['fed_mass'] * 1e3:.2f} | |",
        f"| d50 fed (mm) | {pm(coarse, 'd50_mm_fed')} | {pm(fine, 'd50_mm_fed')} | "
        f"{f3(d_d50, '+.1f')} |",
        f"| bonds broken | {pm(coarse, 'bonds_broken', '.4g')} | {pm(fine, 'bonds_broken', '.4g')} | "
        f"{f3(rel(coarse['bonds_broken'], fine['bonds_broken']), '+.1f')} |",
        f"| wall time (s) | {f3(coarse['wall_seconds'], '.0f')} | "
        f"{f3(fine['wall_seconds'], '.0f')} | |",
    ]
    for k, L in enumerate(lengths):
        pc = coarse["passing_fed"][k] if coarse["passing_fed"] else None
        pf = fine["passing_fed"][k] if fine["passing_fed"] else None
        lines.append(f"| passing {L:g} mm (fed) | {f3(pc, '.3f')} | {f3(pf, '.3f')} | |")
    if args.members > 1:
        lines += ["", "Paired by member (dt against dt / 2 at the same feed position), "
                  "relative differences (%):", "",
                  "| quantity | per member | mean +/- standard error |", "|---|---|---|"]
        for key, label in (("feed_to_discharge", "feed-to-discharge"), ("d50_mm_fed", "d50 fed"),
                           ("bonds_broken", "bonds broken")):
            p = paired[key]
            lines.append(f"| {label} | {', '.join(f3(d, '+.1f') for d in p['differences'])} | "
                         f"{f3(p['mean'], '+.1f')} +/- {f3(p['se'], '.1f')} |")
    lines += ["", f"**{verdict}** (time {'ok' if ok_time else 'not ok'}, "
                  f"d50 {'ok' if ok_d50 else 'not ok'})", ""]
    text = "\n".join(lines)
    with open(os.path.join(args.out, "dt_study.md"), "w") as f:
        f.write(text)
    print(text)
    return 0 if verdict == "PASS" else 2


if __name__ == "__main__":
    sys.exit(main())
