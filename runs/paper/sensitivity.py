#!/usr/bin/python3
"""Sensitivity of the three fracture tests to the inputs the paper does not give.

Every uncited or softened input of the decks (cases.material_parameters(): the softened
Hertz-Mindlin contact moduli, densities, restitution, static and rolling friction; and the
assumed internode lengths of cases.stalk_geometry()) is changed by a factor of 2, one group at
a time, and the relative change of each case's value (bending and compression peak force,
impact energy) from the baseline is reported. EDEM users often soften the contact modulus to
allow a larger time step; the contact-modulus rows show whether the fracture results depend on
it.

    /usr/bin/python3 runs/paper/sensitivity.py --params out/calibration/best.json \\
        --out runs/paper/sensitivity --jobs 2 --stalkdem build/stalkdem

Defaults: nodes 2 and 6, tests impact, bending and compression, the DEFAULT resolution: 12
settings (baseline + 11 variations, see variations()) x 2 nodes x 3 tests = 72 simulations.
Without --params the paper's Table 1 bond parameters are used. Writes OUT/sensitivity.md and
OUT/sensitivity.csv and prints the report; run folders are OUT/runs/<variation>/<case>/.
Rerunning with the same --out reuses finished cases.
"""

import argparse
import concurrent.futures as cf
import csv
import os
import sys
import threading

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import cases  # noqa: E402
import runner  # noqa: E402
from rate_study import (add_study_arguments, load_params, markdown_table,  # noqa: E402
                        relative_change, resolution_named)

RESTITUTION_CAP = 0.95  # a coefficient of restitution x2 would exceed 1 for some pairs

GROUPS = {
    "contact_moduli": ("E_lower", "E_upper", "E_pulp"),
    "densities": ("rho_rind", "rho_pith"),
    "restitution": ("e_skin_skin", "e_skin_pulp", "e_pulp_pulp", "e_skin_steel",
                    "e_pulp_steel"),
    "friction": ("mu_skin_skin", "mu_skin_pulp", "mu_pulp_pulp", "mu_skin_steel",
                 "mu_pulp_steel"),
    "rolling_friction": ("mur_stalk", "mur_steel"),
}
GROUP_LABEL = {
    "contact_moduli": "Hertz-Mindlin contact moduli (softened) of the three stalk materials",
    "densities": "rind and pith densities",
    "restitution": "coefficients of restitution",
    "friction": "static friction coefficients",
    "rolling_friction": "rolling friction coefficients",
    "internode_lengths": "internode lengths (all ten)",
}
# Inputs of material_parameters() that are not varied, and why (printed in the report).
NOT_VARIED = {
    "nu_skin": "cited [A24]; x2 of the pulp value (0.52) exceeds the limit 0.5",
    "nu_pulp": "cited [A24]; x2 (0.52) exceeds the limit 0.5",
}
GEOMETRY_NOTE = ("Internode lengths are varied by x2 only: at x0.5 (62-92 mm) the 150 mm "
                 "bending specimens and the 90 mm impact specimen of internode 2 would cross "
                 "nodes, a different specimen rather than a perturbed one. The specimens stay "
                 "centred on their internode, so a longer internode mainly flattens the "
                 "diameter taper along the specimen.")


class Variation:
    """One setting: a name (folder), a description, the materials and geometry dicts, notes."""

    def __init__(self, name, label, materials, geometry, notes=()):
        self.name, self.label = name, label
        self.materials, self.geometry, self.notes = materials, geometry, list(notes)


def scaled_materials(materials, keys, factor, cap=None):
    """A copy of `materials` with `keys` multiplied by `factor` (and capped); notes of caps."""
    m = dict(materials)
    notes = []
    for k in keys:
        v = materials[k] * factor
        if cap is not None and v > cap:
            notes.append(f"{k}: {materials[k]:g} x {factor:g} = {v:g} capped at {cap:g}")
            v = cap
        m[k] = v
    return m, notes


def variations(materials, geometry):
    """The baseline and every factor-of-2 variation, in report order."""
    out = [Variation("baseline", "baseline (INPUTS.md values)", dict(materials), geometry)]
    for group, keys in GROUPS.items():
        for factor, tag in ((2.0, "x2"), (0.5, "x0.5")):
            cap = RESTITUTION_CAP if group == "restitution" else None
            m, notes = scaled_materials(materials, keys, factor, cap)
            out.append(Variation(f"{group}_{tag}", f"{GROUP_LABEL[group]} {tag}", m, geometry,
                                 notes))
    g = {k: list(v) for k, v in geometry.items()}
    g["lengths"] = [2.0 * x for x in geometry["lengths"]]
    out.append(Variation("internode_lengths_x2", f"{GROUP_LABEL['internode_lengths']} x2",
                         dict(materials), g, [GEOMETRY_NOTE]))
    return out


def group_of(name):
    return name.rsplit("_x", 1)[0]


class _DecksWithGeometry:
    """Stands in for the cases module inside runner: its deck() uses the geometry set for the
    calling thread, so runner.run_case (hashing, reuse, reduction) builds varied-geometry decks
    unchanged. Each worker thread sets its geometry just before its run_case call."""

    def __init__(self, module):
        self._module = module
        self.local = threading.local()

    def __getattr__(self, name):
        return getattr(self._module, name)

    def deck(self, case, params, res=cases.DEFAULT, materials=None, geometry=None, numbers=None):
        g = geometry if geometry is not None else getattr(self.local, "geometry", None)
        return self._module.deck(case, params, res, materials=materials, geometry=g,
                                 numbers=numbers)


_DECKS = _DecksWithGeometry(cases)


def run_case_geometry(case, params, res, root, stalkdem=None, materials=None, geometry=None):
    """runner.run_case with a stalk geometry (cases.stalk_geometry() format) as well."""
    runner.cases = _DECKS  # installed on first use, not on import
    _DECKS.local.geometry = geometry
    try:
        return runner.run_case(case, params, res, root, stalkdem, materials=materials)
    finally:
        _DECKS.local.geometry = None


def changes(baseline, varied):
    """{case name: relative change of value} (None where a run failed or has no value)."""
    out = {}
    for name, b in baseline.items():
        v = varied.get(name, {})
        bad = "error" in b or "error" in v
        out[name] = None if bad else relative_change(v.get("value"), b.get("value"))
    return out


def group_sentence(group, entries):
    """One sentence for a group from [(variation label, case name, change or None)]."""
    label = GROUP_LABEL[group]
    known = [(lab, c, ch) for lab, c, ch in entries if ch is not None]
    failed = [f"{c} ({lab})" for lab, c, ch in entries if ch is None]
    if not known:
        return f"{label}: no result (every run failed or is missing)."
    lab, c, ch = max(known, key=lambda e: abs(e[2]))
    s = (f"{label[0].upper() + label[1:]}: max |change| {100 * abs(ch):.2f} % "
         f"({c}, {lab}: {100 * ch:+.2f} %)")
    if failed:
        s += f"; no value for {', '.join(failed)}"
    return s + "."


VALUE_NAME = {"impact": "impact energy (J)", "bending": "peak force (N)",
              "compression": "peak force (N)"}


def write_report(out, settings, results, case_list, meta):
    """settings: [Variation]; results: {variation name: {case name: result}}."""
    base = results["baseline"]
    names = [c.name for c in case_list]
    cases_by_name = {c.name: c for c in case_list}
    md = ["# Sensitivity to the uncited and softened inputs", "",
          f"Parameters: {meta['params']}. Resolution: {meta['resolution']}. Value = "
          "bending / compression peak force, impact energy consumed. Change = (value - baseline) "
          "/ baseline.", "", "Command: `" + meta["command"] + "`", "", "## Summary", ""]
    by_group = {}
    for v in settings[1:]:
        ch = changes(base, results[v.name])
        by_group.setdefault(group_of(v.name), []).extend(
            (v.name, n, ch[n]) for n in names)
    md += [f"- {group_sentence(g, e)}" for g, e in by_group.items()]
    unbroken = sorted({f"{n} ({v.name})" for v in settings for n in names
                       if results[v.name][n].get("bonds_broken") == 0
                       and cases_by_name[n].test != "impact"})
    if unbroken:
        md += ["", "WARNING: no bond broke in " + ", ".join(unbroken) + ": the value there is "
               "the press load at the end of its travel, not a fracture load."]
    md += ["", "Not varied: " + "; ".join(f"{k} ({why})" for k, why in NOT_VARIED.items()) + "."]
    notes = [f"{v.name}: {n}" for v in settings for n in v.notes]
    if notes:
        md += ["", "Notes:", ""] + [f"- {n}" for n in notes]
    md += ["", "## Baseline", "",
           markdown_table(["case", "value", "bonds broken", "error"],
                          [[n, _g(base[n].get("value")), base[n].get("bonds_broken"),
                            _err(base[n])] for n in names]), "",
           "## Relative change from the baseline (%)", ""]
    header = ["variation"] + names
    rows, csv_rows = [], []
    for v in settings:
        res_v = results[v.name]
        ch = changes(base, res_v)
        rows.append([v.name] + [("error" if "error" in res_v[n] else "") if ch[n] is None
                                else f"{100 * ch[n]:+.2f}" for n in names])
        for c in case_list:
            r = res_v[c.name]
            csv_rows.append([v.name, group_of(v.name) if v.name != "baseline" else "baseline",
                             c.test, c.node, c.name, _g(r.get("value"), ".6g"),
                             _g(base[c.name].get("value"), ".6g"), _g(ch[c.name], ".6g"),
                             r.get("bonds_broken", ""), base[c.name].get("bonds_broken", ""),
                             _g(r.get("wall_s"), ".1f"), _err(r)])
    md += [markdown_table(header, rows), "",
           "## Bonds broken", "",
           markdown_table(header, [[v.name] + [results[v.name][n].get("bonds_broken")
                                               for n in names] for v in settings]), ""]
    md += ["Values: " + ", ".join(f"{t} = {VALUE_NAME[t]}" for t in VALUE_NAME) + "."]
    text = "\n".join(md)
    with open(os.path.join(out, "sensitivity.md"), "w") as f:
        f.write(text)
    with open(os.path.join(out, "sensitivity.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["variation", "group", "test", "node", "case", "value", "baseline_value",
                    "relative_change", "bonds_broken", "baseline_bonds_broken", "wall_s",
                    "error"])
        w.writerows(csv_rows)
    return text


def _g(x, spec=".4g"):
    return "" if x is None else format(x, spec)


def _err(r):
    e = r.get("error")
    return "" if not e else e.strip().splitlines()[0][:120]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_study_arguments(ap, cases.TESTS)
    ap.add_argument("--only", nargs="+", metavar="VARIATION",
                    help="run only these variations (the baseline always runs)")
    ap.add_argument("--resolution", choices=("default", "full"), default="default")
    a = ap.parse_args(argv)
    res = resolution_named(a.resolution)
    params = load_params(a.params)
    settings = variations(cases.material_parameters(params=params), cases.stalk_geometry())
    if a.only:
        known = {v.name for v in settings}
        unknown = set(a.only) - known
        if unknown:
            ap.error(f"unknown variation(s) {sorted(unknown)}; known: {sorted(known)}")
        settings = [v for v in settings if v.name == "baseline" or v.name in a.only]
    case_list = cases.all_cases(nodes=tuple(a.nodes), tests=tuple(a.tests))
    os.makedirs(a.out, exist_ok=True)
    n = len(settings) * len(case_list)
    print(f"sensitivity: {len(settings)} settings x {len(case_list)} cases = {n} simulations, "
          f"{a.jobs} at a time", flush=True)
    results = {v.name: {} for v in settings}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        futs = {(v.name, c.name): pool.submit(run_case_geometry, c, params, res,
                                              os.path.join(a.out, "runs", v.name), a.stalkdem,
                                              v.materials, v.geometry)
                for v in settings for c in case_list}
        for (vn, cn), fut in futs.items():
            r = fut.result()
            results[vn][cn] = r
            msg = r["error"].strip().splitlines()[0] if r.get("error") else r.get("value")
            print(f"  {vn} {cn}: {msg}", flush=True)
    meta = {"params": a.params or "Table 1 (cases.table1_parameters())",
            "resolution": f"{a.resolution} ({res})",
            "command": " ".join(["/usr/bin/python3", "runs/paper/sensitivity.py"] +
                                (argv if argv is not None else sys.argv[1:]))}
    print(write_report(a.out, settings, results, case_list, meta))


if __name__ == "__main__":
    main()
