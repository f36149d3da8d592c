#!/usr/bin/env python3
"""Recompute every error of Table 2 of Zhang et al. (2020), BioResources 15(4) 9337-9350.

Checks, each against the printed number to half a unit of its last printed digit:
  1. each row's error (%) from its test and simulated values, with the paper's Eq. 1:
     delta = |M - N| / M * 100, M = test value, N = simulated value
     (section "Numerical Simulation of Impact Fracturing of Corn Stalks"; the bending and
     compression sections say their error is computed "the same as above");
  2. the "Average Error" row (3.83, 5.95, 7.86 %; also quoted in the abstract, the results text
     and conclusion 2 as the errors of impact, bending and compression): the arithmetic mean of
     the 12 row errors of a column (the paper states no formula; this is the one that matches);
  3. the "Root mean square error" row (4.22, 6.47, 8.26 %): sqrt(mean(delta_i^2)) over the same
     12 row errors (no formula printed either);
  4. the crusher validation error 8.77 % from the times 1.14 s (test) and 1.04 s (simulation)
     in specimens_and_tests.csv, with the same Eq. 1.
Rows 2 and 3 are recomputed from the unrounded row errors (and, for information, from the printed
row errors). Python standard library only. Exit status 0 when everything matches or the mismatch
is listed in KNOWN_DISCREPANCIES, 1 on any other mismatch, 2 on unreadable or malformed data.

Usage: check_table2.py [--data-dir DIR]   (default: data/ next to this script)
"""

import argparse
import csv
import math
import sys
from decimal import Decimal
from pathlib import Path

TESTS = (
    ("impact_energy", "J"),
    ("bending_force", "N"),
    ("compression_force", "N"),
)

# Mismatches between a recomputed and a printed number that are accepted, each with the reason.
# Key: (check, test, row) where row is the Table 2 row number (1..12) or "average"/"rms"/"crusher".
# Every entry must also be explained in data/README.md ("Known discrepancies").
# The transcription found none: every printed number is reproduced to its printed precision.
KNOWN_DISCREPANCIES = {}


def half_unit(printed):
    """Half a unit of the last printed digit of a number string, e.g. "4.59" -> 0.005."""
    exponent = Decimal(printed).as_tuple().exponent
    return 0.5 * 10.0 ** exponent


def relative_error_percent(test, sim):
    """Eq. 1 of the paper: |M - N| / M * 100 with M the test value and N the simulated one."""
    return abs(sim - test) / test * 100.0


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


class Checker:
    def __init__(self):
        self.mismatches = []
        self.known_hits = []
        self.lines = []
        self.count = 0

    def compare(self, check, test, row, recomputed, printed):
        self.count += 1
        tol = half_unit(printed)
        # A tiny slack absorbs binary rounding of values that sit exactly on the half unit.
        ok = abs(recomputed - float(printed)) <= tol * (1.0 + 1e-9)
        key = (check, test, str(row))
        status = "ok"
        if not ok:
            if key in KNOWN_DISCREPANCIES:
                status = "KNOWN"
                self.known_hits.append(key)
            else:
                status = "MISMATCH"
                self.mismatches.append(key)
        self.lines.append(
            f"{check:<14} {test:<18} {str(row):>7} {recomputed:>12.4f} {printed:>9} "
            f"{'+-' + format(tol, 'g'):>8}  {status}"
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data-dir",
        type=Path,
        default=Path(__file__).resolve().parent / "data",
        help="folder holding table2_results.csv, table2_summary.csv, specimens_and_tests.csv",
    )
    args = parser.parse_args()

    try:
        rows = read_csv(args.data_dir / "table2_results.csv")
        summary = read_csv(args.data_dir / "table2_summary.csv")
        specimens = {r["quantity"]: r for r in read_csv(args.data_dir / "specimens_and_tests.csv")}
    except (OSError, KeyError, csv.Error) as err:
        print(f"cannot read the data: {err}", file=sys.stderr)
        return 2

    # Table 2 as printed: nodes 2, 4, 6, 8 with three rows each.
    nodes = [r["node_number"] for r in rows]
    if nodes != [n for n in ("2", "4", "6", "8") for _ in range(3)]:
        print(f"table2_results.csv: expected 12 rows for nodes 2,4,6,8 x3, got {nodes}", file=sys.stderr)
        return 2

    checker = Checker()
    checker.lines.append(
        f"{'check':<14} {'test':<18} {'row':>7} {'recomputed':>12} {'printed':>9} {'tol':>8}  status"
    )
    try:
        for test, unit in TESTS:
            errors = []
            printed_errors = []
            for r in rows:
                m = float(r[f"{test}_test_{unit}"])
                n = float(r[f"{test}_sim_{unit}"])
                printed = r[f"{test}_error_percent"]
                delta = relative_error_percent(m, n)
                errors.append(delta)
                printed_errors.append(float(printed))
                checker.compare("row_error", test, r["row"], delta, printed)

            mean = sum(errors) / len(errors)
            rms = math.sqrt(sum(e * e for e in errors) / len(errors))
            stats = {s["statistic"]: s["printed_value_percent"] for s in summary if s["test"] == test}
            checker.compare("average_error", test, "average", mean, stats["average_error"])
            checker.compare("rms_error", test, "rms", rms, stats["rms_error"])
            mean_p = sum(printed_errors) / len(printed_errors)
            rms_p = math.sqrt(sum(e * e for e in printed_errors) / len(printed_errors))
            checker.lines.append(
                f"{'  (info)':<14} {test:<18} {'':>7} from the printed row errors: "
                f"mean {mean_p:.4f}, rms {rms_p:.4f}"
            )

        t_test = float(specimens["crusher_time_test"]["value"])
        t_sim = float(specimens["crusher_time_sim"]["value"])
        checker.compare(
            "crusher_error",
            "crushing_time",
            "crusher",
            relative_error_percent(t_test, t_sim),
            specimens["crusher_time_error"]["value"],
        )
    except (KeyError, ValueError, ZeroDivisionError) as err:
        print(f"malformed data: {err!r}", file=sys.stderr)
        return 2

    print("\n".join(checker.lines))
    for key in checker.known_hits:
        print(f"known discrepancy {key}: {KNOWN_DISCREPANCIES[key]}")
    unused = sorted(set(KNOWN_DISCREPANCIES) - set(checker.known_hits))
    for key in unused:
        print(f"note: known discrepancy {key} no longer occurs; remove it from the list")
    if checker.mismatches:
        print(f"FAIL: {len(checker.mismatches)} mismatch(es): {checker.mismatches}")
        return 1
    print(f"all {checker.count} printed numbers reproduced (known discrepancies accepted: {len(checker.known_hits)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
