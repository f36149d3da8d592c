#!/usr/bin/python3
"""What the calibrated stalk's fracture values owe to its softened contact moduli.

Runs Table 2 cases of one parameter set (default: calibrated_parameters.json) in variants and
writes study.md and study.csv (value, first-fracture load, bonds broken, whether the peak is the
end of the travel) and curves.png (the press curves of the softened and the 1 mm variants):
  - "softened": the set as calibrated, with INPUTS.md's softened contact moduli;
  - "measured": the same bonds with the measured compression moduli [A24] for every contact;
  - "measured, rb_upper x f": the upper-skin disk radius scaled by f (nodes 6 and 8): can any
    upper-skin bond strength give both the bending and the compression of the upper section?
  - "measured, R = 1 mm": half the paper's particle radius, the set rescaled to it
    (cases.rescaled_for_radius), nodes 6 and 8: is the upper section's answer a resolution
    limit (4-8 particles per ring at the paper's 2 mm)?

    /usr/bin/python3 runs/paper/contact_moduli_study.py --out out/contact_moduli --jobs 2

Finished cases are reused (runner.run_case) when their deck and executable are unchanged.
"""

import argparse
import concurrent.futures as cf
import csv
import dataclasses
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))
sys.path.insert(0, HERE)

import cases  # noqa: E402
import cli_args  # noqa: E402
import runner  # noqa: E402
from rate_study import load_params, markdown_table  # noqa: E402

UPPER_NODES = (6, 8)
RB_UPPER_FACTORS = (0.75, 0.5)
FINE_RADIUS = 1e-3
FINE_NAME = f"measured, R = {FINE_RADIUS * 1e3:g} mm"


def variants(params):
    """[(name, parameter set, resolution, cases)] of the study."""
    measured = dict(params, **cases.measured_contact_moduli())
    every = cases.all_cases()
    upper = cases.all_cases(nodes=UPPER_NODES)
    out = [("softened", params, cases.DEFAULT, every),
           ("measured", measured, cases.DEFAULT, every)]
    for f in RB_UPPER_FACTORS:
        out.append((f"measured, rb_upper x {f:g}",
                    dict(measured, rb_upper=params["rb_upper"] * f), cases.DEFAULT, upper))
    fine = dataclasses.replace(cases.DEFAULT, particle_radius=FINE_RADIUS)
    out.append((FINE_NAME, measured, fine, upper))
    return out


def folder(name):
    return "".join(ch if ch.isalnum() else "_" for ch in name).strip("_")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--params", default=os.path.join(HERE, "calibrated_parameters.json"),
                    help="calibrate.py best.json (default: the calibrated set)")
    ap.add_argument("--jobs", type=cli_args.at_least(1), default=os.cpu_count() or 2)
    ap.add_argument("--stalkdem", default=runner.default_stalkdem())
    a = ap.parse_args(argv)
    params = load_params(a.params)
    tasks = [(name, c, p, res) for name, p, res, cs in variants(params) for c in cs]
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        futs = [(name, c, pool.submit(runner.run_case, c, p, res,
                                      os.path.join(a.out, "runs", folder(name)), a.stalkdem))
                for name, c, p, res in tasks]
        rows = []
        for name, c, fut in futs:
            r = fut.result()
            rows.append({"variant": name, "case": c.name, "value": r.get("value"),
                         "first_fracture_peak": r.get("first_fracture_peak"),
                         "bonds_broken": r.get("bonds_broken"),
                         "bonds_formed": r.get("bonds_formed"),
                         "peak_at_travel_end": bool(r.get("peak_at_travel_end")),
                         "wall_s": r.get("wall_s"), "error": r.get("error", "")[:200]})
            print(f"{name:28s} {c.name:22s} {rows[-1]['value']}", flush=True)
    write(a.out, rows)
    plot_curves(a.out)


def write(out, rows):
    with open(os.path.join(out, "study.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    names = list(dict.fromkeys(r["variant"] for r in rows))
    case_names = [c.name for c in cases.all_cases()]
    got = {(r["variant"], r["case"]): r for r in rows}

    def cell(r):
        if r is None:
            return ""
        if r["value"] is None:
            return "error"
        unit = "J" if r["case"].startswith("impact") else "N"
        end = " **end**" if r["peak_at_travel_end"] in (True, "True") else ""
        first = _number(r.get("first_fracture_peak"))
        ff = (f", first fracture {first:.4g} N" if first is not None
              and abs(first - float(r["value"])) > 1e-9 * abs(first) else "")
        return f"{float(r['value']):.4g} {unit}{end} ({r['bonds_broken']} broken{ff})"
    lines = ["# Contact moduli study", "",
             "Value (bonds broken); **end**: the press force was still rising at the end of "
             "the travel (no fracture peak); first fracture: the load where the press force "
             "first fell 10 % below its running maximum, where that is not the largest load "
             "(observables.first_fracture_peak).", "",
             markdown_table(["case"] + names,
                            [[c] + [cell(got.get((n, c))) for n in names] for c in case_names])]
    with open(os.path.join(out, "study.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


def _number(x):
    """A CSV cell or a result value as a float; None for an empty cell."""
    return None if x is None or x == "" else float(x)


def plot_curves(out, variants_shown=("softened", FINE_NAME)):
    """curves.png: force against press travel of the upper section's bending and compression
    cases in `variants_shown`, with the Table 2 mean and each run's first fracture (from its
    result.json). Returns the marked points, {(variant, case): (travel in mm, load in N)}."""
    import calibrate  # noqa: E402 (TEST_COLUMN; imported here: the study runs without it)
    import figures  # noqa: E402
    import matplotlib.pyplot as plt  # noqa: E402
    means = {}
    for r in cases.table2_rows():
        for t in ("bending", "compression"):
            means.setdefault((t, int(r["node_number"])), []).append(
                float(r[calibrate.TEST_COLUMN[t]]))
    marked = {}
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, (test, node) in zip(axes.flat, [(t, n) for t in ("bending", "compression")
                                            for n in UPPER_NODES]):
        case = f"{test}_node{node}_r1"
        for name in variants_shown:
            run = os.path.join(out, "runs", folder(name), case)
            if not os.path.exists(os.path.join(run, "curve.csv")):
                continue
            with open(os.path.join(run, "curve.csv"), newline="") as f:
                data = [(float(d["displacement_m"]) * 1e3, float(d["force_N"]))
                        for d in csv.DictReader(f)]
            line, = ax.plot([x for x, _ in data], [y for _, y in data], lw=1, label=name)
            with open(os.path.join(run, "result.json")) as f:
                r = json.load(f)
            if r.get("displacement_at_first_fracture") is not None:
                marked[(name, case)] = (r["displacement_at_first_fracture"] * 1e3,
                                        r["first_fracture_peak"])
                ax.plot(*marked[(name, case)], "o", color=line.get_color(), ms=5)
        m = means[(test, node)]
        ax.axhline(sum(m) / len(m), color="k", ls="--", lw=0.8, label="test (Table 2 mean)")
        ax.set_title(f"{test}, internode {node}")
        ax.set_xlabel("press travel (mm)")
        ax.set_ylabel("force (N)")
        ax.legend(fontsize=7)
    fig.suptitle("dots: first fracture (first 10 % load drop)")
    fig.tight_layout()
    figures.save(fig, os.path.join(out, "curves.png"))
    return marked


if __name__ == "__main__":
    main()
