#!/usr/bin/python3
"""Tests of postproc/paper_report.py on a small hand-computed table and on the paper's Table 2.

The small table's errors, averages and RMS values are worked out by hand in the comments; the
full Table 2 check compares with the paper's printed averages (runs/paper/data), which the
report code does not read for its own statistics.
"""

import csv
import math
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(SOURCE, "postproc"))

import paper_report as pr  # noqa: E402

DATA = os.path.join(SOURCE, "runs", "paper", "data")


def small_rows():
    """Two bending rows and one impact row.

    Bending: test 100 and 200 N; paper EDEM 110 and 190 N -> errors 10 % and 5 %;
    column A 90 and 220 N -> 10 % and 10 %; column B 105 N and missing -> 5 % and NaN (n = 1: average and RMS 5 %).
    Impact: test 4 J, paper 4.2 J -> 5 %; A 3 J -> 25 %; B 5 J -> 25 %.
    """
    return [
        {"test": "bending", "node": 2, "replicate": 1, "section": "lower",
         "test_value": 100.0, "paper_sim": 110.0,
         "paper_error_percent": 10.0, "columns": {"A": 90.0, "B": 105.0}},
        {"test": "bending", "node": 4, "replicate": 1, "test_value": 200.0, "paper_sim": 190.0,
         "paper_error_percent": 5.0, "columns": {"A": 220.0, "B": None}},
        {"test": "impact", "node": 2, "replicate": 1, "test_value": 4.0, "paper_sim": 4.2,
         "paper_error_percent": 5.0, "columns": {"A": 3.0, "B": 5.0}},
    ]


class ErrorTest(unittest.TestCase):
    def test_eq1_divides_by_the_test_value(self):
        # Table 2 row 1, impact: |3.92 - 4.1| / 3.92 = 4.5918 % (printed 4.59).
        self.assertAlmostEqual(pr.relative_error_percent(3.92, 4.1), 4.591836734693878, places=12)
        self.assertTrue(math.isnan(pr.relative_error_percent(1.0, None)))
        self.assertTrue(math.isnan(pr.relative_error_percent(0.0, 1.0)))


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.out = os.path.join(self.tmp.name, "report")

    def tearDown(self):
        self.tmp.cleanup()

    def test_small_table_statistics_and_files(self):
        curves = {("bending", "lower", "A"): ([0.0, 1e-3, 2e-3], [0.0, 90.0, 30.0]),
                  ("bending", 4, "A"): ([0.0, 1e-3], [0.0, 220.0]),
                  ("bending", 4, "B"): ([0.0, 0.5e-3, 1e-3], [0.0, 150.0, 140.0])}
        params = {"Table 1 parameters": [{"pair": "lower-lower", "kn": 5.5e9},
                                         {"pair": "pulp|pulp", "kn": 5.05e8}]}
        meta = {"command": "suite.py --quick", "wall time (s)": 12.5}
        out = pr.write_report(self.out, small_rows(), {"best_objective": 0.0123}, curves, params,
                              meta, paper_summary_csv=os.path.join(DATA, "table2_summary.csv"))
        b = out["stats"]["bending"]
        # paper: mean(10, 5) = 7.5; RMS sqrt((100 + 25) / 2) = 7.90569...
        self.assertAlmostEqual(b["paper"]["average"], 7.5, places=12)
        self.assertAlmostEqual(b["paper"]["rms"], math.sqrt(62.5), places=12)
        self.assertAlmostEqual(b["A"]["average"], 10.0, places=12)
        self.assertAlmostEqual(b["A"]["rms"], 10.0, places=12)
        self.assertAlmostEqual(b["B"]["average"], 5.0, places=12)
        self.assertAlmostEqual(b["B"]["rms"], 5.0, places=12)  # the missing row is left out
        self.assertEqual((b["B"]["n"], b["B"]["n_total"]), (1, 2))
        self.assertAlmostEqual(out["stats"]["impact"]["A"]["average"], 25.0, places=12)
        self.assertNotIn("compression", out["stats"])

        with open(out["report"]) as f:
            text = f.read()
        self.assertIn("suite.py --quick", text)
        self.assertIn("0.0123", text)
        self.assertIn("| 7.91 |", text)  # the paper's bending RMS recomputed on these two rows
        self.assertIn("n=1/2", text)  # column B is partial and says so
        self.assertIn("| 5.95 |", text)  # the paper's printed bending average, from the CSV
        self.assertIn("pulp\\|pulp", text)  # a '|' in a cell does not break the table
        self.assertIn("Parameters used", text)

        with open(out["results_csv"], newline="") as f:
            recs = list(csv.DictReader(f))
        self.assertEqual(len(recs), 3 * 2)  # rows x columns
        by = {(r["test"], r["node"], r["column"]): r for r in recs}
        self.assertAlmostEqual(float(by[("bending", "4", "A")]["error_percent"]), 10.0, places=9)
        self.assertEqual(by[("bending", "4", "B")]["value"], "")
        self.assertAlmostEqual(float(by[("impact", "2", "A")]["paper_error_recomputed_percent"]),
                               5.0, places=9)

        names = sorted(os.path.basename(p) for p in out["plots"])
        self.assertEqual(names, ["curves_bending.png", "table2_parity.png"])
        for p in out["plots"]:
            with open(p, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
            self.assertIn(os.path.basename(p), text)

    def test_rows_without_a_fracture_peak_are_marked_and_counted(self):
        rows = small_rows()
        for r in rows:
            if r["test"] == "bending" and r["node"] == 4:
                r["no_peak"] = {"A": True}
        out = pr.write_report(self.out, rows, None, {}, None, {},
                              paper_summary_csv=os.path.join(DATA, "table2_summary.csv"))
        with open(out["report"]) as f:
            text = f.read()
        line = [ln for ln in text.splitlines() if "rows without a fracture peak" in ln]
        self.assertEqual(len(line), 1)  # bending only: no other test has a flagged row
        self.assertIn("| 1 of 2 | 0 of 2 |", line[0])  # columns A and B
        self.assertIn("220 *no peak*", text)
        self.assertEqual(text.count("*no peak*"), 2)  # the row, and the note that explains it
        # The statistics are unchanged by the mark.
        self.assertAlmostEqual(out["stats"]["bending"]["A"]["average"], 10.0, places=12)

    def test_printed_values_come_from_the_given_file(self):
        path = os.path.join(self.tmp.name, "summary.csv")
        with open(path, "w") as f:
            f.write("statistic,test,printed_value_percent,printed_row_label\n"
                    "average_error,bending_force,12.345,Average Error\n")
        out = pr.write_report(self.out, small_rows(), None, {}, {}, {}, paper_summary_csv=path)
        with open(out["report"]) as f:
            text = f.read()
        self.assertIn("12.35", text)
        self.assertNotIn("5.95", text)
        missing = pr.write_report(self.out, small_rows(), None, {}, {}, {},
                                  paper_summary_csv=os.path.join(self.tmp.name, "none.csv"))
        with open(missing["report"]) as f:
            self.assertIn("were not found", f.read())

    def test_bad_test_name(self):
        rows = small_rows()
        rows[0]["test"] = "tension"
        with self.assertRaisesRegex(ValueError, "tension"):
            pr.write_report(self.out, rows, None, {}, {}, {})

    def test_table2_reproduces_the_printed_averages(self):
        """The paper's own EDEM values give its printed average and RMS errors (to 0.005 %)."""
        rows = []
        with open(os.path.join(DATA, "table2_results.csv"), newline="") as f:
            for r in csv.DictReader(f):
                for test, prefix in (("impact", "impact_energy"), ("bending", "bending_force"),
                                     ("compression", "compression_force")):
                    rows.append({"test": test, "node": int(r["node_number"]),
                                 "replicate": int(r["replicate"]),
                                 "test_value": float(r[prefix + "_test_J" if test == "impact"
                                                       else prefix + "_test_N"]),
                                 "paper_sim": float(r[prefix + "_sim_J" if test == "impact"
                                                      else prefix + "_sim_N"]),
                                 "paper_error_percent": float(r[prefix + "_error_percent"]),
                                 "columns": {"copy": float(r[prefix + "_sim_J" if test == "impact"
                                                             else prefix + "_sim_N"])}})
        out = pr.write_report(self.out, rows, None, {}, {}, {})
        printed = {"impact": (3.83, 4.22), "bending": (5.95, 6.47), "compression": (7.86, 8.26)}
        for test, (avg, rms) in printed.items():
            s = out["stats"][test]["copy"]
            self.assertEqual(s["n"], 12)
            self.assertLessEqual(abs(s["average"] - avg), 0.005, test)
            self.assertLessEqual(abs(s["rms"] - rms), 0.005, test)
        with open(out["report"]) as f:
            text = f.read()
        for value in ("3.83", "4.22", "5.95", "6.47", "7.86", "8.26"):
            self.assertIn(value, text)


if __name__ == "__main__":
    unittest.main()
