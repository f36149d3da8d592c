#!/usr/bin/python3
"""All Table 2 cases of the paper (impact, bending, compression at internodes 2, 4, 6, 8) with
stalkdem, for each parameter set, and a report folder comparing them with the tests and the
paper's EDEM values.

    /usr/bin/python3 runs/paper/suite.py --out out/paper           # default resolution
    /usr/bin/python3 runs/paper/suite.py --out out/paper --full    # 3 re-packed replicates,
                                                                   # half the loading speeds
Columns (parameter sets), when their file exists:
  - "Table 1": the paper's parameters as printed (cases.table1_parameters());
  - "calibrated brittle": runs/paper/calibrated_brittle_parameters.json (calibrate.py
    --model brittle: the paper's brittle parallel bonds, calibrated on nodes 2, 4, 6, 8);
  - "calibrated": runs/paper/calibrated_parameters.json (calibrate.py on nodes 2, 4, 6, 8,
    softening bonds with calibrated fracture energies);
  - "hold-out": runs/paper/holdout_parameters.json (calibrate.py on nodes 2 and 6 only; its
    errors on nodes 4 and 8 are the honest ones).
The default resolution runs one specimen per node and test (the three replicates of a node in
Table 2 are compared with it); --full cuts three specimens per node whose diameters differ by
-3 / 0 / +3 % (an assumed specimen scatter) and halves the loading speeds.
Finished cases are reused when their deck is unchanged, so a rerun resumes.
"""

import argparse
import concurrent.futures as cf
import csv
import json
import math
import os
import platform
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))
sys.path.insert(0, HERE)

import cases  # noqa: E402
import cli_args  # noqa: E402
import paper_report  # noqa: E402
import runner  # noqa: E402

TEST_KEYS = {"impact": ("impact_energy_test_J", "impact_energy_sim_J",
                        "impact_energy_error_percent"),
             "bending": ("bending_force_test_N", "bending_force_sim_N",
                         "bending_force_error_percent"),
             "compression": ("compression_force_test_N", "compression_force_sim_N",
                             "compression_force_error_percent")}
HOLDOUT_UNSEEN = (4, 8)


def parameter_sets():
    sets = {"Table 1": (cases.table1_parameters(), None)}
    for label, name in (("calibrated brittle", "calibrated_brittle_parameters.json"),
                        ("calibrated", "calibrated_parameters.json"),
                        ("hold-out", "holdout_parameters.json")):
        path = os.path.join(HERE, name)
        if os.path.exists(path):
            with open(path) as f:
                info = json.load(f)
            sets[label] = (info["deck_parameters"], info)
    return sets


def run_all(sets, full, out, jobs, stalkdem, nodes=cases.NODES, tests=cases.TESTS, ranks=1):
    res = cases.FULL if full else cases.DEFAULT
    reps = (1, 2, 3) if full else (1,)
    todo = [(label, c) for label in sets
            for c in cases.all_cases(replicates=reps, nodes=nodes, tests=tests)]
    results = {}
    with cf.ThreadPoolExecutor(max_workers=jobs) as pool:
        futs = {pool.submit(runner.run_case, c, sets[label][0], res,
                            os.path.join(out, "runs", label.replace(" ", "_")), stalkdem, None,
                            ranks):
                (label, c) for label, c in todo}
        for n, fut in enumerate(cf.as_completed(futs), 1):
            label, c = futs[fut]
            r = fut.result()
            results[(label, c.test, c.node, c.replicate)] = r
            msg = r.get("error", "").splitlines()[0] if "error" in r else \
                f"{r['value']:.4g} {'J' if c.test == 'impact' else 'N'}"
            print(f"[{n}/{len(todo)}] {label:10s} {c.name:24s} {msg}  ({r['wall_s']:.0f} s)",
                  flush=True)
    return results, res, reps


def report_rows(results, sets, full):
    rows = []
    for r in cases.table2_rows():
        node, rep = int(r["node_number"]), int(r["replicate"])
        for test, (tk, sk, ek) in TEST_KEYS.items():
            cols, no_peak = {}, {}
            for label in sets:
                got = results.get((label, test, node, rep if full else 1), {})
                cols[label] = got.get("value")
                no_peak[label] = bool(got.get("peak_at_travel_end"))
            rows.append({"test": test, "node": node, "replicate": rep,
                         "test_value": float(r[tk]), "paper_sim": float(r[sk]),
                         "paper_error_percent": float(r[ek]), "columns": cols,
                         "no_peak": no_peak})
    return rows


def holdout_summary(rows):
    """Average and RMS errors of the hold-out column on the nodes its calibration never saw."""
    out = {}
    for test in TEST_KEYS:
        errs = [paper_report.relative_error_percent(r["test_value"], r["columns"].get("hold-out"))
                for r in rows if r["test"] == test and r["node"] in HOLDOUT_UNSEEN]
        errs = [e for e in errs if math.isfinite(e)]
        if errs:
            out[f"hold-out {test} on nodes 4, 8: average / RMS error (%)"] = (
                f"{sum(errs) / len(errs):.2f} / {math.sqrt(sum(e * e for e in errs) / len(errs)):.2f}"
                f" (n = {len(errs)})")
    return out


def curves(results, out):
    got = {}
    for (label, test, node, rep), r in results.items():
        if test == "impact" or rep != 1 or "error" in r:
            continue
        path = os.path.join(out, "runs", label.replace(" ", "_"), f"{test}_node{node}_r{rep}",
                            "curve.csv")
        with open(path, newline="") as f:
            data = list(csv.DictReader(f))
        got[(test, node, label)] = ([float(d["displacement_m"]) for d in data],
                                    [float(d["force_N"]) for d in data])
    return got


def parameter_tables(sets):
    tables = {}
    for label, (p, info) in sets.items():
        rows = []
        moduli = cases.material_parameters(params=p)
        # a skin-pulp pair gets its own line only where the set gives it its own values
        own = [r for r in cases.PAIR_ROWS if any(f"{k}_{r}" in p for k in cases.BOND_KEYS)]
        pulp = "inner pulp" + ("" if len(own) == 2 else
                               " (and skin-pulp)" if not own else
                               f" (and {'upper' if own == ['lower_pulp'] else 'lower'} skin-pulp)")
        names = {"lower": "lower skin", "upper": "upper skin (and lower-upper)", "pulp": pulp,
                 "lower_pulp": "lower skin-pulp", "upper_pulp": "upper skin-pulp"}
        for m in cases.MATERIAL_ROWS + tuple(own):
            b, material = cases.bond_row(p, m), cases.PAIR_ROWS.get(m, m)
            rows.append({"bonds of": names[m],
                         "kn (N/m^3)": f"{b['kn']:.4g}", "ks (N/m^3)": f"{b['ks']:.4g}",
                         "sigma_c (Pa)": f"{b['sn']:.5g}", "tau_c (Pa)": f"{b['ss']:.4g}",
                         "disk radius (mm)": f"{b['rb'] * 1e3:.4g}",
                         "fracture energy (J/m^2)": (f"{b['gf']:.4g}" if cases.softening(p)
                                                     else "- (brittle)"),
                         "contact radius at / after bonding (mm)":
                             f"{p['rc_bond'] * 1e3:g} / {p[f'rca_{material}'] * 1e3:g}",
                         "contact Young's modulus (Pa)": (f"{moduli[f'E_{m}']:.4g}" if m == material
                                                          else "its materials'")})
        tables[label] = rows
    m = cases.material_parameters()
    tables["materials and contacts (all columns; runs/paper/INPUTS.md; a set's own contact "
           "moduli are in its table)"] = [{"input": k, "value": f"{v:.4g}"} for k, v in m.items()]
    return tables


def observables_table(results):
    """Per case: every observable the issue asks for."""
    lines = ["", "## Observables per case", "",
             "Peak force, displacement at peak, initial stiffness, post-peak drop and energy to "
             "peak for the press tests; energy consumed by the hammer for impact; bonds broken "
             "by mode and by material pair; fracture location (median coordinate of the broken "
             "bonds along the specimen axis, m: x for bending and compression with 0 at the "
             "specimen's start, z for impact with the clamp face at 0). **end** marks a press "
             "test whose peak is the end of the press travel (force still rising: no fracture "
             "peak; the value is the force at the end).", "",
             "| column | case | value | disp. at peak (mm) | k0 (kN/m) | drop | E to peak (J) | "
             "max KE / work | broken (formed) | by mode | by pair | location (mm) | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (label, test, node, rep), r in sorted(results.items()):
        if "error" in r:
            lines.append(f"| {label} | {r['case']} | error: {r['error'].splitlines()[0][:80]} |"
                         + " |" * 11)
            continue
        f = lambda k, s=1.0, d=3: (f"{r[k] * s:.{d}g}" if r.get(k) is not None else "-")
        loc = r.get("fracture_location_m") or {}
        med = loc.get("median")
        end = " **end**" if r.get("peak_at_travel_end") else ""
        lines.append(
            f"| {label} | {r['case']} | {r['value']:.4g}{end} | {f('displacement_at_peak', 1e3)} | "
            f"{f('initial_stiffness', 1e-3)} | {f('post_peak_drop')} | {f('energy_to_peak')} | "
            f"{f('kinetic_max_over_work')} | {r['bonds_broken']} ({r['bonds_formed']}) | "
            f"{', '.join(f'{k} {v}' for k, v in sorted(r['bonds_broken_by_mode'].items()))} | "
            f"{', '.join(f'{k} {v}' for k, v in sorted(r['bonds_broken_by_pair'].items()))} | "
            f"{med * 1e3:.1f} | {r['wall_s']:.0f} |" if med is not None else
            f"| {label} | {r['case']} | {r['value']:.4g} | - | - | - | - | - | "
            f"{r['bonds_broken']} ({r['bonds_formed']}) | - | - | - | {r['wall_s']:.0f} |")
    return lines


def version(stalkdem):
    try:
        return subprocess.run([stalkdem, "--version"], capture_output=True,
                              text=True).stdout.strip()
    except OSError:
        return "unknown"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/paper")
    ap.add_argument("--full", action="store_true", help="three replicates, half the speeds")
    ap.add_argument("--jobs", type=cli_args.at_least(1), default=os.cpu_count() or 2)
    ap.add_argument("--columns", nargs="+", help="parameter sets to run (default: all found)")
    ap.add_argument("--nodes", type=int, nargs="+", default=list(cases.NODES),
                    choices=cases.NODES, help="a subset of the Table 2 nodes (a quick look)")
    ap.add_argument("--tests", nargs="+", default=list(cases.TESTS), choices=cases.TESTS)
    ap.add_argument("--ranks", type=cli_args.at_least(1), default=1,
                    help="MPI ranks per case (mpiexec -n); the results do not depend on it")
    ap.add_argument("--stalkdem", default=runner.default_stalkdem())
    a = ap.parse_args(argv)
    if not os.path.exists(a.stalkdem):
        sys.exit(f"suite.py: no stalkdem executable at {a.stalkdem} (build first: "
                 f"bash runs/setup.sh, or pass --stalkdem)")
    sets = parameter_sets()
    if a.columns:
        unknown = set(a.columns) - set(sets)
        if unknown:
            sys.exit(f"suite.py: unknown column(s) {sorted(unknown)}; known: {list(sets)}")
        sets = {k: v for k, v in sets.items() if k in a.columns}
    t0 = time.time()
    results, res, reps = run_all(sets, a.full, a.out, a.jobs, a.stalkdem, tuple(a.nodes),
                                 tuple(a.tests), a.ranks)
    rows = report_rows(results, sets, a.full)
    summary = holdout_summary(rows)
    for label, (_, info) in sets.items():
        if info:
            summary[f"{label}: calibrated on nodes"] = info.get("nodes")
            summary[f"{label}: candidates evaluated / simulations"] = (
                f"{info.get('evaluations')} / {info.get('simulations')}")
            summary[f"{label}: calibration wall time (s)"] = info.get("wall_seconds_total",
                                                                      info.get("wall_seconds_this_run"))
    wall = time.time() - t0
    for label in sets:
        ends = sorted(f"{k[1]} {k[2]} r{k[3]}" for k, r in results.items()
                      if k[0] == label and r.get("peak_at_travel_end"))
        summary[f"{label}: press tests without a fracture peak (value = force at the end of "
                f"the travel)"] = f"{len(ends)}: {', '.join(ends) or 'none'}"
    meta = {"command": " ".join(["/usr/bin/python3", "runs/paper/suite.py"] + (argv or sys.argv[1:])),
            "stalkdem": version(a.stalkdem), "machine": f"{platform.node()} ({os.cpu_count()} cores)",
            "resolution": f"{'full' if a.full else 'default'}: {res}",
            "replicates simulated per node": len(reps),
            "simulations": len(results),
            "of them reused from an earlier run of the same deck": sum(
                bool(r.get("reused")) for r in results.values()),
            "wall time (s)": f"{wall:.0f}",
            "failed cases": sum("error" in r for r in results.values())}
    out = paper_report.write_report(a.out, rows, summary, curves(results, a.out),
                                     parameter_tables(sets), meta)
    with open(out["report"], "a") as f:
        f.write("\n".join(observables_table(results)) + "\n")
    with open(os.path.join(a.out, "cases.json"), "w") as f:
        json.dump({f"{k[0]}/{k[1]}_node{k[2]}_r{k[3]}": v for k, v in results.items()}, f,
                  indent=1, default=float)
    print(f"report: {out['report']}  ({wall:.0f} s)")
    for label in sets:
        for test in TEST_KEYS:
            errs = [paper_report.relative_error_percent(r["test_value"], r["columns"][label])
                    for r in rows if r["test"] == test]
            errs = [e for e in errs if math.isfinite(e)]
            if errs:
                print(f"  {label:10s} {test:12s} average {sum(errs) / len(errs):6.2f} %  RMS "
                      f"{math.sqrt(sum(e * e for e in errs) / len(errs)):6.2f} %")
    return 1 if meta["failed cases"] else 0


if __name__ == "__main__":
    sys.exit(main())
