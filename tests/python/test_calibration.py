#!/usr/bin/python3
"""Tests of postproc/calibration.py: mapping, keys, convergence, resuming, failures.

The objective is an analytic function with a known minimiser, so the expected answer does not
come from the code under test. Resuming is checked by interrupting a run (an evaluator that
raises after some batches, or a log whose last line is cut in half) and comparing the
resumed run with an uninterrupted one.
"""

import json
import math
import os
import sys
import tempfile
import unittest
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "postproc"))

import calibration as cal  # noqa: E402

TARGET = {"kn": 5.5e9, "ks": 5.5e8, "ratio": 0.3}
SPACE = [("kn", 1e8, 1e11, True), ("ks", 1e7, 1e10, True), ("ratio", 0.0, 1.0, False)]


def error_of(p):
    """Shifted quadratic: zero exactly at TARGET (log10 for the stiffnesses)."""
    return ((math.log10(p["kn"]) - math.log10(TARGET["kn"])) ** 2
            + (math.log10(p["ks"]) - math.log10(TARGET["ks"])) ** 2
            + 4.0 * (p["ratio"] - TARGET["ratio"]) ** 2)


class Recorder:
    """An evaluate_batch that records every candidate it runs and can fail on purpose."""

    def __init__(self, fail_after_batches=None):
        self.batches = []
        self.fail_after_batches = fail_after_batches

    def __call__(self, batch):
        if self.fail_after_batches is not None and len(self.batches) >= self.fail_after_batches:
            raise KeyboardInterrupt("simulated kill")
        self.batches.append([dict(p) for p in batch])
        return [{"rms": error_of(p), "cases": [1, 2, 3]} for p in batch]

    @property
    def keys(self):
        return [cal.param_key(p) for b in self.batches for p in b]


OPTIONS = dict(n_doe=10, n_iter=4, batch_size=3, polish_evals=80, seed=3,
               polish_xatol=1e-4, polish_fatol=1e-10)


def objective(result):
    return result["rms"]


def logged_keys(path):
    with open(path) as f:
        return [json.loads(line)["key"] for line in f if line.strip()]


class ParameterSpaceTest(unittest.TestCase):
    def test_round_trip_and_log_midpoint(self):
        space = cal.ParameterSpace(SPACE)
        mid = space.to_physical([0.5, 0.5, 0.5])
        # Log scale: the midpoint is the geometric mean, sqrt(1e8 * 1e11) = 10^9.5.
        self.assertAlmostEqual(mid["kn"] / 10 ** 9.5, 1.0, delta=1e-12)
        self.assertAlmostEqual(mid["ratio"], 0.5, delta=1e-15)
        u = space.to_unit({"kn": 1e9, "ks": 1e10, "ratio": 0.25})
        np.testing.assert_allclose(u, [1.0 / 3.0, 1.0, 0.25], atol=1e-12)
        self.assertEqual(space.to_physical([-1, 2, 0.5])["kn"], 1e8)  # clipped to the cube

    def test_bad_spaces(self):
        with self.assertRaises(ValueError):
            cal.ParameterSpace([("a", 1.0, 1.0, False)])
        with self.assertRaises(ValueError):
            cal.ParameterSpace([("a", 0.0, 1.0, True)])
        with self.assertRaises(ValueError):
            cal.ParameterSpace([("a", 0, 1), ("a", 0, 2)])


class KeyTest(unittest.TestCase):
    def test_key_is_stable_to_12_digits(self):
        a = {"kn": 5.5e9, "ratio": 0.3}
        self.assertEqual(cal.param_key(a), cal.param_key({"ratio": 0.3, "kn": 5.5e9}))
        self.assertEqual(cal.param_key(a), cal.param_key({"kn": 5.5e9 * (1 + 1e-15), "ratio": 0.3}))
        moved = {"kn": 5.5e9 * (1 + 1e-9), "ratio": 0.3}
        self.assertNotEqual(cal.param_key(a), cal.param_key(moved))
        self.assertNotEqual(cal.param_key(a), cal.param_key({"kn": 5.5e9, "ratio": 0.31}))


class CalibrationTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.space = cal.ParameterSpace(SPACE)

    def tearDown(self):
        self.tmp.cleanup()

    def log(self, name):
        return os.path.join(self.tmp.name, name)

    def test_finds_the_minimum(self):
        ev = Recorder()
        out = cal.calibrate(self.space, ev, objective, self.log("a.jsonl"), **OPTIONS)
        # Tolerance: 1 % in the stiffnesses (0.0043 in log10) and 0.005 in the ratio.
        self.assertLess(abs(math.log10(out["best_params"]["kn"] / TARGET["kn"])), 0.0043)
        self.assertLess(abs(math.log10(out["best_params"]["ks"] / TARGET["ks"])), 0.0043)
        self.assertLess(abs(out["best_params"]["ratio"] - TARGET["ratio"]), 0.005)
        self.assertAlmostEqual(out["best_objective"], error_of(out["best_params"]), delta=1e-15)
        self.assertEqual(out["n_from_log"], 0)
        self.assertEqual(out["n_new"], len(ev.keys))
        self.assertEqual(len(set(ev.keys)), len(ev.keys), "a candidate was evaluated twice")
        # Batches: the design in one batch, then batch_size per surrogate round.
        self.assertEqual(len(ev.batches[0]), OPTIONS["n_doe"])
        for b in ev.batches[1:1 + OPTIONS["n_iter"]]:
            self.assertEqual(len(b), OPTIONS["batch_size"])
        # The log holds one line per evaluation, with the fields the caller relies on.
        with open(self.log("a.jsonl")) as f:
            recs = [json.loads(line) for line in f]
        self.assertEqual(len(recs), out["n_new"])
        for field in ("key", "params", "result", "objective", "wall_s", "phase"):
            self.assertIn(field, recs[0])
        self.assertEqual(recs[0]["result"]["cases"], [1, 2, 3])

    def test_surrogate_rounds_improve_on_the_design(self):
        ev = Recorder()
        doe_only = cal.calibrate(self.space, ev, objective, None,
                                 **dict(OPTIONS, n_iter=0, polish_evals=0))
        ev2 = Recorder()
        with_rounds = cal.calibrate(self.space, ev2, objective, None,
                                    **dict(OPTIONS, n_iter=6, polish_evals=0))
        self.assertLess(with_rounds["best_objective"], 0.5 * doe_only["best_objective"])

    def test_resume_after_a_kill_replays_without_re_running(self):
        full = cal.calibrate(self.space, Recorder(), objective, self.log("full.jsonl"), **OPTIONS)

        path = self.log("killed.jsonl")
        killer = Recorder(fail_after_batches=3)  # design + 2 surrogate rounds, then "killed"
        with self.assertRaises(KeyboardInterrupt):
            cal.calibrate(self.space, killer, objective, path, **OPTIONS)
        before = logged_keys(path)
        self.assertEqual(len(before), OPTIONS["n_doe"] + 2 * OPTIONS["batch_size"])

        again = Recorder()
        resumed = cal.calibrate(self.space, again, objective, path, **OPTIONS)
        self.assertFalse(set(again.keys) & set(before), "a logged candidate was run again")
        self.assertEqual(resumed["n_from_log"], len(before))
        self.assertEqual(resumed["n_new"] + resumed["n_from_log"], full["n_new"])
        self.assertEqual(resumed["best_params"], full["best_params"])
        self.assertEqual(resumed["best_objective"], full["best_objective"])
        # The same candidate sequence: the two logs hold the same keys in the same order.
        self.assertEqual(logged_keys(path), logged_keys(self.log("full.jsonl")))

        # A third run finds everything in the log.
        third = Recorder()
        out = cal.calibrate(self.space, third, objective, path, **OPTIONS)
        self.assertEqual(third.batches, [])
        self.assertEqual(out["n_new"], 0)
        self.assertEqual(out["best_params"], full["best_params"])

    def test_a_log_of_another_context_is_refused_not_reused(self):
        # The key hashes only the calibrated parameters: a block run with other held values
        # would otherwise take the logged results of the first as its own.
        opts = dict(OPTIONS, n_doe=3, n_iter=0, polish_evals=0)
        path = self.log("ctx.jsonl")
        first = cal.calibrate(self.space, Recorder(), objective, path, context={"held": 1},
                              **opts)
        same = Recorder()
        again = cal.calibrate(self.space, same, objective, path, context={"held": 1}, **opts)
        self.assertEqual((same.batches, again["n_from_log"]), ([], first["n_new"]))
        with self.assertRaisesRegex(ValueError, "another context"):
            cal.calibrate(self.space, Recorder(), objective, path, context={"held": 2}, **opts)
        # A record without a context (a log older than contexts) is reused by any run.
        old = self.log("old.jsonl")
        cal.calibrate(self.space, Recorder(), objective, old, **opts)
        none = Recorder()
        cal.calibrate(self.space, none, objective, old, context={"held": 2}, **opts)
        self.assertEqual(none.batches, [])

    def test_lazy_results_are_logged_as_they_arrive(self):
        path = self.log("lazy.jsonl")

        def evaluate(batch):
            for i, p in enumerate(batch):
                if i == 4:
                    raise RuntimeError("worker died")
                yield {"rms": error_of(p)}

        with self.assertRaises(RuntimeError):
            cal.calibrate(self.space, evaluate, objective, path, **OPTIONS)
        self.assertEqual(len(logged_keys(path)), 4)
        # Resuming from the middle of a batch (4 of its 10 logged) gives the uninterrupted
        # run's answer: logged and new candidates enter the surrogate in the same order.
        again = Recorder()
        resumed = cal.calibrate(self.space, again, objective, path, **OPTIONS)
        full = cal.calibrate(self.space, Recorder(), objective, None, **OPTIONS)
        self.assertEqual(len(again.batches[0]), OPTIONS["n_doe"] - 4)
        self.assertEqual(resumed["best_params"], full["best_params"])

    def test_truncated_last_line_is_ignored_with_a_warning(self):
        path = self.log("cut.jsonl")
        full = cal.calibrate(self.space, Recorder(), objective, path, **OPTIONS)
        with open(path, "rb") as f:
            data = f.read()
        lines = data.splitlines(keepends=True)
        cut_key = json.loads(lines[5])["key"]
        # Keep six lines, the sixth only half written (no newline): a process killed mid-write.
        with open(path, "wb") as f:
            f.write(b"".join(lines[:5]) + lines[5][: len(lines[5]) // 2])
        again = Recorder()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = cal.calibrate(self.space, again, objective, path, **OPTIONS)
        self.assertTrue(any("partially written" in str(w.message) for w in caught))
        self.assertIn(cut_key, again.keys)  # the lost candidate is run again ...
        self.assertEqual(out["n_from_log"], 5)  # ... and only the 5 complete ones are reused
        self.assertEqual(out["best_params"], full["best_params"])
        # The file is clean again: every line parses.
        with open(path) as f:
            for line in f:
                json.loads(line)

    def test_failed_evaluations_get_the_penalty_and_are_logged(self):
        path = self.log("fail.jsonl")

        def evaluate(batch):
            out = []
            for p in batch:
                if p["ratio"] > 0.8:
                    out.append({"error": "solver diverged"})
                elif p["ratio"] < 0.05:
                    out.append(None)
                else:
                    out.append({"rms": error_of(p)})
            return out

        res = cal.calibrate(self.space, evaluate, objective, path, penalty=1e3, **OPTIONS)
        with open(path) as f:
            recs = [json.loads(line) for line in f]
        failed = [r for r in recs if r["result"] is None or "error" in r["result"]]
        self.assertGreater(len(failed), 0)
        self.assertEqual(res["n_failed"], len(failed))
        for r in failed:
            self.assertEqual(r["objective"], 1e3)
        self.assertLess(abs(res["best_params"]["ratio"] - TARGET["ratio"]), 0.01)

        # retry_failed re-runs exactly the failed ones.
        seen = []

        def recount(batch):
            seen.extend(cal.param_key(p) for p in batch)
            return evaluate(batch)

        cal.calibrate(self.space, recount, objective, path, penalty=1e3, retry_failed=True,
                      **OPTIONS)
        self.assertEqual(set(seen), {r["key"] for r in failed})

    def test_initial_points_are_in_the_first_batch(self):
        ev = Recorder()
        cal.calibrate(self.space, ev, objective, None, initial=[TARGET],
                      **dict(OPTIONS, n_iter=0, polish_evals=0))
        self.assertEqual(len(ev.batches), 1)
        self.assertEqual(ev.batches[0][0], TARGET)


if __name__ == "__main__":
    unittest.main()
