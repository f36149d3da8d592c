#!/usr/bin/python3
"""postproc/cli_args.py and the commands that use it: a number that is not one, not finite or
out of range stops the command with exit code 2 and the option's name, before it runs."""

import argparse
import os
import subprocess
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
sys.path.insert(0, os.path.join(ROOT, "postproc"))

import cli_args  # noqa: E402


class Types(unittest.TestCase):
    def test_bounds_and_kinds(self):
        jobs, speed, scale = cli_args.at_least(1), cli_args.above(0.0), \
            cli_args.at_least(0.0, float)
        self.assertEqual(jobs("3"), 3)
        self.assertIsInstance(jobs("3"), int)
        self.assertEqual(speed("0.25"), 0.25)
        self.assertEqual(scale("0"), 0.0)  # the bound itself is allowed by at_least
        for parse, text, message in ((jobs, "0", "'0' is not a whole number >= 1"),
                                     (jobs, "1.5", "'1.5' is not a whole number >= 1"),
                                     (jobs, "two", "'two' is not a whole number"),
                                     (speed, "0", "'0' is not a number > 0"),
                                     (speed, "-1e-3", "is not a number > 0"),
                                     (speed, "nan", "'nan' is not a number > 0"),
                                     (speed, "inf", "'inf' is not a number > 0"),
                                     (scale, "-0.1", "'-0.1' is not a number >= 0")):
            with self.assertRaises(argparse.ArgumentTypeError) as ctx:
                parse(text)
            self.assertIn(message, str(ctx.exception))


class Commands(unittest.TestCase):
    """Each command refuses a bad number with exit code 2 naming the option (argparse stops
    before main() does anything)."""

    CASES = [
        ("runs/paper/suite.py", ["--jobs", "0"], "argument --jobs: '0' is not a whole number"),
        ("runs/paper/suite.py", ["--ranks", "-1"], "argument --ranks"),
        ("runs/paper/calibrate.py", ["--out", "x", "--doe", "0"], "argument --doe"),
        ("runs/paper/calibrate.py", ["--out", "x", "--particle-radius", "0"],
         "argument --particle-radius: '0' is not a number > 0"),
        ("runs/paper/calibrate.py", ["--out", "x", "--nodes", "3"], "invalid choice: 3"),
        ("runs/paper/rate_study.py", ["--out", "x", "--compression-speeds", "nan"],
         "argument --compression-speeds"),
        ("runs/paper/sensitivity.py", ["--out", "x", "--jobs", "0"], "argument --jobs"),
        ("runs/paper/contact_moduli_study.py", ["--jobs", "x"], "argument --jobs"),
        ("runs/crusher/make_decks.py", ["--feed-speed", "0"], "argument --feed-speed"),
        ("runs/crusher/make_decks.py", ["--stalks", "0"], "argument --stalks"),
        ("runs/crusher/dt_study.py", ["--members", "0"], "argument --members"),
        ("runs/gap/gap.py", ["paper", "--out", "x", "--crusher-time", "-1"],
         "argument --crusher-time: '-1' is not a number > 0"),
    ]

    def test_bad_numbers_are_refused_by_name(self):
        for script, args, message in self.CASES:
            out = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, script)] + args,
                                 capture_output=True, text=True, cwd=HERE, timeout=60)
            self.assertEqual(out.returncode, 2, (script, args, out.stderr))
            self.assertIn(message, out.stderr, (script, args))


if __name__ == "__main__":
    unittest.main()
