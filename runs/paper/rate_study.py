#!/usr/bin/python3
"""Loading-rate convergence study of the bending and compression tests.

The paper loads at 5 mm/min (bending) and 10 mm/min (compression); simulating that in real time
is out of reach, so the decks load faster (cases.DEFAULT). This study justifies the faster speed:
each case is rerun at half and a quarter of it, and the peak force at the default speed must
change by less than 2 % when the speed is halved, while the specimen's kinetic energy stays a
small, reported fraction of the press work up to the peak.

    /usr/bin/python3 runs/paper/rate_study.py --params out/calibration/best.json \\
        --out runs/paper/rate_study --jobs 2 --stalkdem build/stalkdem

Defaults: nodes 2 and 6, tests bending and compression, speeds = the DEFAULT resolution's speed
(bending 0.25 m/s, compression 0.25 m/s), half and a quarter of it: 2 tests x 2 nodes x 3 speeds
= 12 simulations. Without --params the paper's Table 1 parameters are used. Writes
OUT/rate_study.md and OUT/rate_study.csv and prints the tables; the run folders are
OUT/runs/<test>_v<speed>/<case>/. Rerunning with the same --out reuses finished cases.
"""

import argparse
import concurrent.futures as cf
import csv
import dataclasses
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import cases  # noqa: E402
import cli_args  # noqa: E402
import runner  # noqa: E402

# The paper's loading speeds (Zhang et al. 2020, "Materials and Methods"), m/s.
PAPER_SPEED = {"bending": 5e-3 / 60.0, "compression": 10e-3 / 60.0}
TESTS = ("bending", "compression")
TOLERANCE = 0.02  # the criterion: < 2 % change of the peak when the speed is halved
KE_LIMIT = 0.05   # our reading of "a small fraction": max kinetic energy < 5 % of the work


def load_params(path):
    """Deck parameters: the "deck_parameters" dict of a calibrate.py best.json, or Table 1."""
    if not path:
        return cases.table1_parameters()
    with open(path) as f:
        data = json.load(f)
    if "deck_parameters" not in data:
        raise ValueError(f"{path}: no 'deck_parameters' entry (expected calibrate.py best.json)")
    return {k: v if isinstance(v, str) else float(v) for k, v in data["deck_parameters"].items()}


def add_study_arguments(ap, tests):
    """The options this study and sensitivity.py share: parameter set, nodes, tests, output
    folder, parallel jobs, executable."""
    ap.add_argument("--params", help="calibrate.py best.json (default: Table 1 parameters)")
    ap.add_argument("--nodes", type=int, nargs="+", default=[2, 6], choices=cases.NODES)
    ap.add_argument("--tests", nargs="+", choices=tests, default=list(tests))
    ap.add_argument("--out", required=True)
    ap.add_argument("--jobs", type=cli_args.at_least(1), default=2)
    ap.add_argument("--stalkdem", default=runner.default_stalkdem())


def resolution_named(name):
    return {"default": cases.DEFAULT, "full": cases.FULL}[name]


def default_speeds(res, test):
    """The resolution's speed of `test`, half and a quarter of it (m/s)."""
    v = getattr(res, f"{test}_speed")
    return [v, v / 2.0, v / 4.0]


def with_speed(res, test, speed):
    return dataclasses.replace(res, **{f"{test}_speed": speed})


def relative_change(value, reference):
    """(value - reference) / reference, or None where either is missing or reference is 0."""
    if value is None or reference is None or reference == 0:
        return None
    return (value - reference) / reference


def changes_vs_slower(speeds, peaks):
    """For each speed, the relative change of its peak from the next slower speed's peak.

    speeds and peaks are parallel lists in any order; the slowest speed gets None.
    """
    order = sorted(range(len(speeds)), key=lambda i: speeds[i])
    out = [None] * len(speeds)
    for a, b in zip(order[1:], order[:-1]):  # a is faster, b the next slower
        out[a] = relative_change(peaks[a], peaks[b])
    return out


def _close(a, b):
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0)


def verdict(test, default_speed, rows, tolerance=TOLERANCE, ke_limit=KE_LIMIT):
    """One verdict line for `test` from its rows (dicts with node, speed, peak_force,
    kinetic_max_over_work, bonds_broken, error).

    PASS if at every node the peak at default_speed differs from the peak at default_speed / 2
    by less than `tolerance`; FAIL (with the numbers) otherwise; NOT TESTED if a run at either
    speed is missing or failed. The kinetic energy fraction at default_speed is reported with
    the ke_limit check on its own, and nodes whose default-speed run broke no bond are named.
    """
    nodes = sorted({r["node"] for r in rows})
    worst, missing, parts = 0.0, [], []
    ke_worst = None
    for n in nodes:
        at = {r["speed"]: r for r in rows if r["node"] == n}
        fast = next((r for v, r in at.items() if _close(v, default_speed)), None)
        slow = next((r for v, r in at.items() if _close(v, default_speed / 2)), None)
        if fast is None or slow is None or fast.get("error") or slow.get("error"):
            missing.append(n)
            continue
        ch = relative_change(fast.get("peak_force"), slow.get("peak_force"))
        if ch is None:
            missing.append(n)
            continue
        worst = max(worst, abs(ch))
        parts.append(f"node {n}: {100 * ch:+.2f} %")
        ke = fast.get("kinetic_max_over_work")
        if ke is not None:
            ke_worst = ke if ke_worst is None else max(ke_worst, ke)
    head = (f"{test}: peak force at {default_speed:g} m/s vs {default_speed / 2:g} m/s "
            f"(criterion |change| < {100 * tolerance:g} %)")
    if missing:
        status = "NOT TESTED" if not parts else "FAIL"
        detail = f"no usable pair of runs for node(s) {', '.join(map(str, missing))}"
        if parts:
            detail = "; ".join(parts) + "; " + detail
        line = f"{status}: {head}: {detail}"
    else:
        status = "PASS" if worst < tolerance else "FAIL"
        line = f"{status}: {head}: {'; '.join(parts)} (max {100 * worst:.2f} %)"
    unbroken = sorted({r["node"] for r in rows if _close(r["speed"], default_speed)
                       and not r.get("error") and r.get("bonds_broken") == 0})
    if unbroken:
        line += (f". WARNING: no bond broke at node(s) {', '.join(map(str, unbroken))}: "
                 "the peak there is the load at the end of the travel, not a fracture load")
    if ke_worst is not None:
        ke_status = "small" if ke_worst < ke_limit else "NOT small"
        line += (f". Max kinetic energy / work to peak at {default_speed:g} m/s: "
                 f"{100 * ke_worst:.3g} % ({ke_status}; limit {100 * ke_limit:g} %)")
    return line


def _fmt(x, spec):
    return "" if x is None else format(x, spec)


def markdown_table(header, rows):
    """GitHub Markdown table; cells are str()-ed, '|' escaped, None printed empty."""
    def cell(x):
        return "" if x is None else str(x).replace("|", "\\|").replace("\n", " ")
    lines = ["| " + " | ".join(cell(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


TABLE_HEADER = ["speed (m/s)", "x paper speed", "peak force (N)", "change vs next slower (%)",
                "displacement at peak (mm)", "max KE / work to peak (%)", "wall (s)", "steps",
                "bonds broken", "error"]
CSV_HEADER = ["test", "node", "speed_m_s", "speed_over_paper", "peak_force_N",
              "change_vs_slower", "displacement_at_peak_m", "kinetic_max_over_work", "wall_s",
              "steps", "bonds_broken", "error"]


def study_rows(results):
    """Rows (dicts) of one test and node from [(speed, result dict)], fastest first, with the
    change from the next slower speed filled in."""
    results = sorted(results, key=lambda sr: -sr[0])
    speeds = [s for s, _ in results]
    peaks = [None if "error" in r else r.get("peak_force") for _, r in results]
    ch = changes_vs_slower(speeds, peaks)
    rows = []
    for (s, r), c in zip(results, ch):
        rows.append({"test": r.get("test"), "node": r.get("node"), "speed": s,
                     "speed_over_paper": s / PAPER_SPEED[r.get("test")],
                     "peak_force": r.get("peak_force"), "change_vs_slower": c,
                     "displacement_at_peak": r.get("displacement_at_peak"),
                     "kinetic_max_over_work": r.get("kinetic_max_over_work"),
                     "wall_s": r.get("wall_s"), "steps": r.get("steps"),
                     "bonds_broken": r.get("bonds_broken"), "error": r.get("error")})
    return rows


def table_cells(row):
    err = row.get("error")
    return [f"{row['speed']:g}", f"{row['speed_over_paper']:.0f}",
            _fmt(row["peak_force"], ".4g"),
            _fmt(None if row["change_vs_slower"] is None else 100 * row["change_vs_slower"],
                 "+.2f"),
            _fmt(None if row["displacement_at_peak"] is None
                 else 1e3 * row["displacement_at_peak"], ".3f"),
            _fmt(None if row["kinetic_max_over_work"] is None
                 else 100 * row["kinetic_max_over_work"], ".3g"),
            _fmt(row["wall_s"], ".1f"), _fmt(row["steps"], "d"), _fmt(row["bonds_broken"], "d"),
            None if not err else err.strip().splitlines()[0][:120]]


def write_report(out, rows_by_key, verdicts, meta):
    md = ["# Loading-rate convergence study", "",
          f"Parameters: {meta['params']}. Resolution: {meta['resolution']}. "
          f"Paper speeds: bending 5 mm/min ({PAPER_SPEED['bending']:.4g} m/s), "
          f"compression 10 mm/min ({PAPER_SPEED['compression']:.4g} m/s). "
          "Change = (peak - peak at the next slower speed) / peak at the next slower speed. "
          "KE = kinetic energy of the specimen's particles (maximum from first contact to the "
          "peak); work = press work on the particles up to the peak.", "",
          "Command: `" + meta["command"] + "`", "", "## Verdicts", ""]
    md += [f"- {v}" for v in verdicts] + [""]
    csv_rows = []
    for (test, node), rows in sorted(rows_by_key.items()):
        md += [f"## {test}, internode {node}", "",
               markdown_table(TABLE_HEADER, [table_cells(r) for r in rows]), ""]
        for r in rows:
            csv_rows.append([r["test"], r["node"], f"{r['speed']:.6g}",
                             f"{r['speed_over_paper']:.6g}", _fmt(r["peak_force"], ".6g"),
                             _fmt(r["change_vs_slower"], ".6g"),
                             _fmt(r["displacement_at_peak"], ".6g"),
                             _fmt(r["kinetic_max_over_work"], ".6g"), _fmt(r["wall_s"], ".1f"),
                             _fmt(r["steps"], "d"), _fmt(r["bonds_broken"], "d"),
                             r["error"] or ""])
    text = "\n".join(md)
    with open(os.path.join(out, "rate_study.md"), "w") as f:
        f.write(text)
    with open(os.path.join(out, "rate_study.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_HEADER)
        w.writerows(csv_rows)
    return text


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_study_arguments(ap, TESTS)
    ap.add_argument("--resolution", choices=("default", "full"), default="default",
                    help="cases.DEFAULT or cases.FULL: the speed whose convergence is checked")
    ap.add_argument("--bending-speeds", type=cli_args.above(0.0), nargs="+",
                    help="m/s (default: the resolution's speed, its half and its quarter)")
    ap.add_argument("--compression-speeds", type=cli_args.above(0.0), nargs="+",
                    help="m/s (as above)")
    a = ap.parse_args(argv)
    res = resolution_named(a.resolution)
    params = load_params(a.params)
    speeds = {"bending": a.bending_speeds or default_speeds(res, "bending"),
              "compression": a.compression_speeds or default_speeds(res, "compression")}
    os.makedirs(a.out, exist_ok=True)
    tasks = [(t, n, v) for t in a.tests for n in a.nodes for v in speeds[t]]
    print(f"rate study: {len(tasks)} simulations, {a.jobs} at a time", flush=True)
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        futs = {(t, n, v): pool.submit(runner.run_case, cases.Case(t, n, 1), params,
                                       with_speed(res, t, v),
                                       os.path.join(a.out, "runs", f"{t}_v{v:g}"), a.stalkdem)
                for t, n, v in tasks}
        results = {}
        for key, fut in futs.items():
            results[key] = fut.result()
            r = results[key]
            print(f"  {key[0]} node {key[1]} at {key[2]:g} m/s: "
                  f"{r.get('error', '').splitlines()[0] if r.get('error') else r.get('value')}",
                  flush=True)
    rows_by_key = {}
    for t in a.tests:
        for n in a.nodes:
            rows_by_key[(t, n)] = study_rows([(v, results[(t, n, v)]) for v in speeds[t]])
    verdicts = [verdict(t, getattr(res, f"{t}_speed"),
                        [r for n in a.nodes for r in rows_by_key[(t, n)]]) for t in a.tests]
    meta = {"params": a.params or "Table 1 (cases.table1_parameters())",
            "resolution": f"{a.resolution} ({res})",
            "command": " ".join(["/usr/bin/python3", "runs/paper/rate_study.py"] +
                                (argv if argv is not None else sys.argv[1:]))}
    print(write_report(a.out, rows_by_key, verdicts, meta))


if __name__ == "__main__":
    main()
