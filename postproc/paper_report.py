#!/usr/bin/python3
"""Write the paper-comparison report: Table 2 side by side with stalkdem's values.

write_report() takes the per-specimen values already computed by the caller (the paper suite
runs the decks and extracts the observables) and writes

  - ``report.md``: run metadata, the parameter sets used, one Markdown table per test (node,
    replicate, test value, the paper's EDEM value and error, then each simulated column with
    its error by the paper's Eq. 1, |test - sim| / test * 100), and the average and RMS errors
    per test and column next to the paper's printed ones;
  - ``results.csv``: every row and column value with its error (long format, one line per
    row and column);
  - PNG plots (matplotlib, Agg backend): force against displacement per test (one subplot per
    node) with the test replicates' and the paper's EDEM peak forces as horizontal lines (the
    paper gives only peaks, no curve data), and a simulated-against-test parity plot.

The average and RMS definitions (arithmetic mean and sqrt(mean(err^2)) of the row errors) are
the ones that reproduce the paper's printed values; see runs/paper/data/README.md.
"""

import csv
import json
import math
import os

import matplotlib

matplotlib.use("Agg")  # batch jobs have no display
import matplotlib.pyplot as plt  # noqa: E402

import figures  # noqa: E402

#: Tests in the paper's order, with the label, unit and the name table2_summary.csv uses.
TESTS = {
    "impact": {"title": "Impact fracture energy", "unit": "J", "summary_name": "impact_energy"},
    "bending": {"title": "Bending fracture force", "unit": "N", "summary_name": "bending_force"},
    "compression": {"title": "Compression fracture force", "unit": "N",
                    "summary_name": "compression_force"},
}

#: Where the transcribed Table 2 summary lives, relative to this file.
DEFAULT_PAPER_SUMMARY = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir,
                                     "runs", "paper", "data", "table2_summary.csv")


def relative_error_percent(test_value, sim_value):
    """The paper's Eq. 1: |M - N| / M * 100, M the test value; NaN when undefined."""
    try:
        m = float(test_value)
        n = float(sim_value)
    except (TypeError, ValueError):
        return float("nan")
    if not (math.isfinite(m) and math.isfinite(n)) or m == 0.0:
        return float("nan")
    return abs(m - n) / abs(m) * 100.0


def error_stats(errors):
    """Average and RMS (sqrt(mean(err^2))) of the finite errors, with their count.

    Missing values (NaN: a failed run) are left out and reported through ``n`` so that a
    partial column is visible as such rather than silently averaged as zero.
    """
    vals = [float(e) for e in errors if e is not None and math.isfinite(float(e))]
    if not vals:
        return {"average": float("nan"), "rms": float("nan"), "n": 0, "n_total": len(errors)}
    return {
        "average": sum(vals) / len(vals),
        "rms": math.sqrt(sum(v * v for v in vals) / len(vals)),
        "n": len(vals),
        "n_total": len(errors),
    }


def read_paper_summary(path):
    """{(statistic, test): printed value} from table2_summary.csv; {} when the file is missing.

    statistic is 'average_error' or 'rms_error'; test is 'impact', 'bending' or
    'compression' (mapped from the CSV's impact_energy, bending_force, compression_force).
    """
    if path is None or not os.path.exists(path):
        return {}
    by_name = {v["summary_name"]: k for k, v in TESTS.items()}
    out = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            test = by_name.get(row.get("test", ""), row.get("test", ""))
            out[(row["statistic"], test)] = float(row["printed_value_percent"])
    return out


def _fmt(value, digits=4):
    """Compact number for tables: '-' for missing, %g otherwise."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "-"
        return f"{value:.{digits}g}"
    return str(value)


def _err(value):
    """An error in percent with two decimals, as the paper prints them; '-' if missing."""
    if value is None or not math.isfinite(float(value)):
        return "-"
    return f"{float(value):.2f}"


def _cell(value, digits=4):
    text = _fmt(value, digits) if not isinstance(value, (dict, list)) else json.dumps(value)
    return text.replace("|", "\\|").replace("\n", " ")


def _md_table(header, rows):
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_cell(v) for v in r) + " |")
    return lines


def _column_labels(rows):
    """Simulated column labels in first-seen order over all rows."""
    labels = []
    for r in rows:
        for label in (r.get("columns") or {}):
            if label not in labels:
                labels.append(label)
    return labels


def _validated(rows):
    out = []
    for i, r in enumerate(rows):
        test = r.get("test")
        if test not in TESTS:
            raise ValueError(f"row {i}: test must be one of {list(TESTS)}, got {test!r}")
        out.append(r)
    return out


def compute_stats(rows):
    """Errors and statistics of all rows: {test: {column: stats}} plus per-row errors.

    Returns (errors, stats): errors[i][label] is row i's error (%) for that column, with the
    key 'paper' for the paper's EDEM value recomputed by Eq. 1; stats[test][label] the
    error_stats of that test's rows.
    """
    rows = _validated(rows)
    labels = _column_labels(rows)
    errors = []
    for r in rows:
        e = {"paper": relative_error_percent(r.get("test_value"), r.get("paper_sim"))}
        for label in labels:
            sim = (r.get("columns") or {}).get(label)
            e[label] = relative_error_percent(r.get("test_value"), sim)
        errors.append(e)
    stats = {}
    for test in TESTS:
        idx = [i for i, r in enumerate(rows) if r["test"] == test]
        if not idx:
            continue
        stats[test] = {label: error_stats([errors[i][label] for i in idx])
                       for label in ["paper"] + labels}
    return errors, stats


def _order_key(value):
    """Sort numbers numerically and anything else (e.g. 'lower') after them, by text."""
    try:
        return (0, float(value), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(value))


def _same_node(row, node):
    """Whether a row belongs to a curve's node: the same node, or a 'section' of that name."""
    for key in ("node", "section"):
        value = row.get(key)
        if value is None:
            continue
        if _order_key(value)[0] == 0 and _order_key(node)[0] == 0:
            if float(value) == float(node):
                return True
        elif str(value) == str(node):
            return True
    return False


def _sorted_rows(rows, test):
    """Rows of one test in the paper's order (node, replicate)."""
    sel = [r for r in rows if r["test"] == test]
    return sorted(sel, key=lambda r: (_order_key(r.get("node")), _order_key(r.get("replicate"))))


def _meta_lines(meta):
    lines = []
    for key, value in (meta or {}).items():
        if isinstance(value, (dict, list)):
            value = json.dumps(value, default=str)
        lines.append(f"- **{key}**: {_fmt(value, 6)}")
    return lines


def _params_lines(params_tables):
    lines = []
    for label, table in (params_tables or {}).items():
        lines += ["", f"### {label}", ""]
        table = list(table or [])
        if not table:
            lines.append("(none)")
            continue
        keys = []
        for entry in table:
            for k in entry:
                if k not in keys:
                    keys.append(k)
        lines += _md_table(keys, [[entry.get(k) for k in keys] for entry in table])
    return lines


def _summary_lines(summary):
    lines = []
    for key, value in summary.items():
        if isinstance(value, float):
            text = _fmt(value, 6)
        elif isinstance(value, (dict, list)):
            text = "`" + json.dumps(value, default=str) + "`"
        else:
            text = str(value)
        lines.append(f"- **{key}**: {text}")
    return lines


def _write_results_csv(path, rows, errors, labels):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["test", "node", "replicate", "test_value", "paper_sim", "paper_error_percent",
                    "paper_error_recomputed_percent", "column", "value", "error_percent"])
        for r, e in zip(rows, errors):
            base = [r["test"], r.get("node"), r.get("replicate"), r.get("test_value"),
                    r.get("paper_sim"), r.get("paper_error_percent"), _num(e["paper"])]
            cols = r.get("columns") or {}
            if not labels:
                w.writerow(base + ["", "", ""])
            for label in labels:
                w.writerow(base + [label, _num(cols.get(label)), _num(e[label])])


def _num(value):
    """A CSV cell: repr-exact float, '' for missing."""
    if value is None:
        return ""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    return repr(v) if math.isfinite(v) else ""


def _plot_curves(out_dir, test, curves, rows, labels):
    """One PNG per test: force (N) against displacement (mm), a subplot per node."""
    entries = {k: v for k, v in curves.items() if k[0] == test}
    if not entries:
        return None
    nodes = sorted({k[1] for k in entries}, key=_order_key)
    ncols = min(2, len(nodes))
    nrows = int(math.ceil(len(nodes) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.0 * ncols, 4.2 * nrows), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, node in zip(axes.ravel(), nodes):
        for k, (_, n, label) in enumerate(sorted(
                [key for key in entries if key[1] == node],
                key=lambda key: labels.index(key[2]) if key[2] in labels else len(labels))):
            d, f = entries[(test, n, label)]
            d = [1e3 * float(v) for v in d]
            f = [float(v) for v in f]
            colour = colours[k % len(colours)]
            ax.plot(d, f, color=colour, lw=1.2, label=str(label))
            if f:
                i = max(range(len(f)), key=lambda j: f[j])
                ax.plot([d[i]], [f[i]], "o", color=colour, ms=5)
        node_rows = [r for r in rows if r["test"] == test and _same_node(r, node)]
        for j, r in enumerate(node_rows):
            tv = r.get("test_value")
            ps = r.get("paper_sim")
            if tv is not None:
                ax.axhline(float(tv), color="k", ls="--", lw=0.8,
                           label="test peaks" if j == 0 else None)
            if ps is not None:
                ax.axhline(float(ps), color="tab:red", ls=":", lw=0.9,
                           label="paper EDEM peaks" if j == 0 else None)
        ax.set_title(f"{TESTS[test]['title']}, node {node}")
        ax.set_xlabel("displacement (mm)")
        ax.set_ylabel("force (N)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(nodes):]:
        ax.set_visible(False)
    fig.tight_layout()
    path = os.path.join(out_dir, f"curves_{test}.png")
    figures.save(fig, path, dpi=110)
    return path


def _plot_parity(out_dir, rows, labels):
    """Simulated against test value per test, the paper's EDEM values included."""
    tests = [t for t in TESTS if any(r["test"] == t for r in rows)]
    if not tests:
        return None
    fig, axes = plt.subplots(1, len(tests), figsize=(4.6 * len(tests), 4.2), squeeze=False)
    for ax, test in zip(axes.ravel(), tests):
        sel = [r for r in rows if r["test"] == test]
        series = [("paper EDEM", [r.get("paper_sim") for r in sel])]
        series += [(label, [(r.get("columns") or {}).get(label) for r in sel]) for label in labels]
        tv_all = [float(r["test_value"]) for r in sel if r.get("test_value") is not None]
        for name, sims in series:
            pts = [(float(r["test_value"]), float(s)) for r, s in zip(sel, sims)
                   if r.get("test_value") is not None and s is not None and math.isfinite(float(s))]
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "o", ms=4, label=name)
        if tv_all:
            lo, hi = min(tv_all), max(tv_all)
            ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        unit = TESTS[test]["unit"]
        ax.set_title(TESTS[test]["title"])
        ax.set_xlabel(f"test ({unit})")
        ax.set_ylabel(f"simulated ({unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(out_dir, "table2_parity.png")
    figures.save(fig, path, dpi=110)
    return path


def write_report(out_dir, rows, summary, curves, params_tables, meta, *,
                 paper_summary_csv=None, title="stalkdem against the paper's Table 2"):
    """Write report.md, results.csv and the PNG plots into out_dir; return what was written.

    rows: list of dicts, one per Table 2 row and test: test ('impact' | 'bending' |
      'compression'), node, replicate, test_value, paper_sim, paper_error_percent (as
      printed), columns ({label: simulated value or None}, one per parameter set, e.g.
      'Table 1 parameters', 'calibrated', 'hold-out'), and optionally no_peak ({label:
      True} where the simulated value is the force at the end of the press travel, not a
      fracture peak: marked in the tables and counted in the summary).
    summary: free dict rendered as the "Calibration summary" section (e.g. the calibration
      engine's summary), or None. A str / path-like is taken as paper_summary_csv instead.
    curves: {(test, node, column label): (displacement in m, force in N)}; one PNG per test
      with a subplot per node. The node may also be a section name (e.g. 'lower'): the
      rows whose 'node' or 'section' equals it give the test and EDEM peak lines.
    params_tables: {label: list of dicts} rendered as "Parameters used" tables.
    meta: free dict (command, wall time, resolution, versions) rendered at the top.
    paper_summary_csv: the transcribed table2_summary.csv with the paper's printed average
      and RMS errors (default: runs/paper/data/table2_summary.csv of this checkout); when it
      is missing the report says so instead of printing numbers from memory.

    Returns {'report', 'results_csv', 'plots' (list of paths), 'stats'} where
    stats[test][label] = {'average', 'rms', 'n', 'n_total'} (%) for label 'paper' (the EDEM
    values recomputed) and every column.
    """
    if isinstance(summary, (str, os.PathLike)):
        paper_summary_csv, summary = summary, None
    if paper_summary_csv is None:
        paper_summary_csv = os.path.normpath(DEFAULT_PAPER_SUMMARY)
    os.makedirs(out_dir, exist_ok=True)
    rows = _validated(list(rows))
    labels = _column_labels(rows)
    errors, stats = compute_stats(rows)
    printed = read_paper_summary(paper_summary_csv)
    err_of = {id(r): e for r, e in zip(rows, errors)}

    lines = [f"# {title}", ""]
    lines += _meta_lines(meta)
    if summary:
        lines += ["", "## Calibration summary", ""] + _summary_lines(summary)
    if params_tables:
        lines += ["", "## Parameters used"] + _params_lines(params_tables)

    lines += ["", "## Summary of errors", "",
              "Errors by the paper's Eq. 1, |test - sim| / test x 100 (%); average = arithmetic "
              "mean, RMS = sqrt(mean(err^2)) over the rows with a value (n)."]
    if not printed:
        lines += ["", f"(The paper's printed averages were not found: {paper_summary_csv}.)"]
    header = ["test", "statistic", "paper printed", "paper EDEM (recomputed)"] + labels
    table = []
    for test, by_label in stats.items():
        for stat, name in (("average", "average_error"), ("rms", "rms_error")):
            row = [test, f"{stat} error (%)", printed.get((name, test))]
            for label in ["paper"] + labels:
                s = by_label[label]
                value = _err(s[stat])
                if s["n"] != s["n_total"]:
                    value += f" (n={s['n']}/{s['n_total']})"
                row.append(value)
            table.append(row)
        if any(r.get("no_peak") for r in rows if r["test"] == test):
            row = [test, "rows without a fracture peak", ""]
            for label in ["paper"] + labels:
                sel = [r for r in rows if r["test"] == test]
                k = sum(bool((r.get("no_peak") or {}).get(label)) for r in sel)
                row.append("" if label == "paper" else f"{k} of {len(sel)}")
            table.append(row)
    lines += [""] + _md_table(header, table)
    if any(r.get("no_peak") for r in rows):
        lines += ["", "A row without a fracture peak has the force at the end of the press "
                  "travel as its value (marked *no peak* below): the stalk had not broken, "
                  "so that value is no fracture force, and its error is not the error of one."]

    for test, info in TESTS.items():
        sel = _sorted_rows(rows, test)
        if not sel:
            continue
        unit = info["unit"]
        lines += ["", f"## {info['title']} ({unit})", ""]
        header = ["node", "replicate", f"test ({unit})", f"paper EDEM ({unit})",
                  "paper error (%)"]
        for label in labels:
            header += [f"{label} ({unit})", f"{label} error (%)"]
        body = []
        for r in sel:
            e = err_of[id(r)]
            line = [r.get("node"), r.get("replicate"), r.get("test_value"), r.get("paper_sim"),
                    r.get("paper_error_percent")]
            for label in labels:
                value = (r.get("columns") or {}).get(label)
                if value is not None and (r.get("no_peak") or {}).get(label):
                    value = f"{_fmt(value)} *no peak*"
                line += [value, _err(e[label])]
            body.append(line)
        for stat in ("average", "rms"):
            name = "average_error" if stat == "average" else "rms_error"
            p = printed.get((name, test))
            line = [f"**{stat}**", "", "", "",
                    p if p is not None else _err(stats[test]["paper"][stat])]
            for label in labels:
                line += ["", _err(stats[test][label][stat])]
            body.append(line)
        lines += _md_table(header, body)

    plots = []
    for test in TESTS:
        path = _plot_curves(out_dir, test, curves or {}, rows, labels)
        if path:
            plots.append(path)
    parity = _plot_parity(out_dir, rows, labels)
    if parity:
        plots.append(parity)
    if plots:
        lines += ["", "## Plots", ""]
        for p in plots:
            name = os.path.basename(p)
            lines.append(f"![{name}]({name})")

    results_csv = os.path.join(out_dir, "results.csv")
    _write_results_csv(results_csv, rows, errors, labels)
    report = os.path.join(out_dir, "report.md")
    with open(report, "w") as f:
        f.write("\n".join(lines) + "\n")
    return {"report": report, "results_csv": results_csv, "plots": plots, "stats": stats}
