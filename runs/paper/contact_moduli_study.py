#!/usr/bin/python3
"""What the calibrated stalk's fracture values owe to its softened contact moduli.

Runs Table 2 cases of one parameter set (default: calibrated_parameters.json) in variants and
writes study.md and study.csv (value, bonds broken, whether the peak is the end of the travel):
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
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))
sys.path.insert(0, HERE)

import cases  # noqa: E402
import runner  # noqa: E402
from rate_study import load_params, markdown_table  # noqa: E402

UPPER_NODES = (6, 8)
RB_UPPER_FACTORS = (0.75, 0.5)
FINE_RADIUS = 1e-3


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
    out.append((f"measured, R = {FINE_RADIUS * 1e3:g} mm", measured, fine, upper))
    return out


def folder(name):
    return "".join(ch if ch.isalnum() else "_" for ch in name).strip("_")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--params", default=os.path.join(HERE, "calibrated_parameters.json"),
                    help="calibrate.py best.json (default: the calibrated set)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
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
                         "bonds_broken": r.get("bonds_broken"),
                         "bonds_formed": r.get("bonds_formed"),
                         "peak_at_travel_end": bool(r.get("peak_at_travel_end")),
                         "wall_s": r.get("wall_s"), "error": r.get("error", "")[:200]})
            print(f"{name:28s} {c.name:22s} {rows[-1]['value']}", flush=True)
    write(a.out, rows)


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
        end = " **end**" if r["peak_at_travel_end"] else ""
        return f"{r['value']:.4g} {unit}{end} ({r['bonds_broken']} broken)"
    lines = ["# Contact moduli study", "",
             "Value (bonds broken); **end**: the press force was still rising at the end of "
             "the travel (no fracture peak).", "",
             markdown_table(["case"] + names,
                            [[c] + [cell(got.get((n, c))) for n in names] for c in case_names])]
    with open(os.path.join(out, "study.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
