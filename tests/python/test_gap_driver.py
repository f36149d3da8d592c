#!/usr/bin/python3
"""Tests of the pure parts of the gap diagnosis driver (runs/gap/effects.py, study.py, gap.py).

No simulation runs. Checked against values worked out here: the pendulum's striking speed
from energy conservation, the effect blocks' deck text (and none at magnitude 0), Table 2's
means and standard errors for one node, the pooled simulation-noise formula, central and
one-sided signature differences on a response that is linear in the magnitude, the blind
twins' magnitudes and signs, the synthetic measurement's noise statistics, the oracle's
change reaching the deck, its place in the batch and its report lines, and the evaluator's
job slots, run order and model.json.

    /usr/bin/python3 -m unittest tests/python/test_gap_driver.py
"""

import concurrent.futures as cf
import contextlib
import dataclasses
import io
import json
import math
import os
import random
import shutil
import sys
import tempfile
import threading
import time
import unittest
from unittest import mock

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "runs", "gap"))
sys.path.insert(0, os.path.join(ROOT, "postproc"))

import numpy as np  # noqa: E402

import effects  # noqa: E402  (puts runs/paper on the path)
import cases  # noqa: E402
import gap  # noqa: E402
import gap_analysis as ga  # noqa: E402
import study  # noqa: E402


class EffectBlocks(unittest.TestCase):
    def test_impact_speed_from_energy_conservation(self):
        # 2.18623 kg, centre of mass 0.31033 m below the pivot, I = 0.249533 kg m^2, released
        # at 120 deg: w^2 = 2 m g L (1 - cos 120) / I; the head edge is 0.430 m out.
        w2 = 2 * 2.18623 * 9.81 * 0.31033 * 1.5 / 0.249533
        self.assertAlmostEqual(effects.impact_speed(), 0.430 * math.sqrt(w2), places=9)
        self.assertAlmostEqual(effects.loading_rate("bending"), 5e-3 / 60, places=12)

    def test_block_text_and_the_baseline(self):
        case = cases.Case("impact", 2, 1)
        self.assertEqual(effects.CATALOGUE["rate"].block(case, 0), "")
        text = effects.blocks(case, {"rate": 0.05, "moisture": -0.02})
        self.assertIn('type = "rate"\nmagnitude = 0.05\nloading_rate = 3.846', text)
        self.assertIn('type = "moisture"\nmagnitude = -0.02\n', text)
        self.assertNotIn("loading_rate", effects.blocks(case, {"moisture": 0.1}))
        self.assertIn("seed = 7", effects.noise_block(7))
        self.assertEqual(effects.noise_block(0), "")

    def test_noise_member_refuses_a_weibull_effect(self):
        with self.assertRaises(ValueError):
            study.model(effect_magnitudes={"weibull": 0.2}, noise_seed=1)


class Measurements(unittest.TestCase):
    def test_table2_node2_impact(self):
        # Table 2, node 2: 3.92, 3.61, 3.75 J -> mean 3.76, SD 0.15524, SE SD / sqrt 3.
        scope = study.Scope(tests=("impact",), nodes=(2,))
        y, se, cov = study.table2_measurements(scope)
        mean = (3.92 + 3.61 + 3.75) / 3
        sd = math.sqrt(((3.92 - mean) ** 2 + (3.61 - mean) ** 2 + (3.75 - mean) ** 2) / 2)
        self.assertAlmostEqual(y[0], mean, places=12)
        self.assertAlmostEqual(se[0], sd / math.sqrt(3), places=12)
        self.assertAlmostEqual(cov[("impact", 2)], sd / mean, places=12)

    def test_curve_features_are_not_measured(self):
        scope = study.Scope(tests=("bending",), nodes=(4,))
        y, se, _ = study.table2_measurements(scope)
        feats = [k["feature"] for k in scope.keys()]
        self.assertEqual(feats, list(study.PRESS_FEATURES))
        self.assertAlmostEqual(y[feats.index("peak")], (221 + 215 + 206) / 3, places=9)
        self.assertTrue(all(math.isnan(v) for f, v in zip(feats, y) if f != "peak"))


class UserData(unittest.TestCase):
    def test_own_table_and_curves(self):
        scope = study.Scope(tests=("impact", "bending"), nodes=(4,))
        with tempfile.TemporaryDirectory() as d:
            table = os.path.join(d, "mine.csv")
            with open(table, "w") as f:
                f.write("node_number,replicate,impact_energy_test_J,bending_force_test_N\n"
                        "4,1,2.0,\n4,2,3.0,\n")
            y, se, _ = study.table2_measurements(scope, table)
            self.assertAlmostEqual(y[0], 2.5, places=12)  # impact: mean of 2 and 3
            self.assertAlmostEqual(se[0], math.sqrt(0.5) / math.sqrt(2), places=12)
            self.assertTrue(math.isnan(y[1]))  # no bending column values
            curves = os.path.join(d, "curves")
            os.makedirs(curves)
            for k, peak in ((1, 200.0), (2, 220.0)):
                # rise linearly to the peak at 2 mm, then fall to half of it at 3 mm
                with open(os.path.join(curves, f"bending_node4_r{k}.csv"), "w") as f:
                    f.write("displacement_m,force_N\n")
                    for i in range(31):
                        x = i * 1e-4
                        force = peak * x / 2e-3 if x <= 2e-3 else peak * (1 - 0.5 * (x - 2e-3) / 1e-3)
                        f.write(f"{x:.6g},{force:.9g}\n")
            y, se = study.add_curves(scope, y, se, curves)
            feats = [kk["feature"] for kk in scope.keys()]
            i = feats.index("peak")
            self.assertAlmostEqual(y[i], 210.0, places=6)
            self.assertAlmostEqual(se[i], math.sqrt(200.0) / math.sqrt(2), places=6)
            j = [n for n, kk in enumerate(scope.keys()) if kk["feature"] == "d_peak"][0]
            self.assertAlmostEqual(y[j], 2e-3, places=9)
            with open(os.path.join(curves, "bending_node4_r3.csv"), "w") as f:
                f.write("displacement_m,force_N\n0,0\n0.001,-5\n")
            with self.assertRaisesRegex(ValueError, "bending_node4_r3.csv: .*never positive"):
                study.add_curves(scope, y, se, curves)
            os.remove(os.path.join(curves, "bending_node4_r3.csv"))
            with open(os.path.join(curves, "wrong_name.csv"), "w") as f:
                f.write("displacement_m,force_N\n0,0\n")
            with self.assertRaises(ValueError):
                study.add_curves(scope, y, se, curves)


    BAD_TABLES = [
        ("node,test\n2,impact\n", "expected a header with node_number"),
        ("", "got no rows"),
        ("node_number,impact_energy_test_J\nx,3\n", "line 2: node_number = 'x'"),
        ("node_number,impact_energy_test_J\n2,3.9\n2,abc\n",
         "line 3: impact_energy_test_J = 'abc', expected a positive number"),
        ("node_number,impact_energy_test_J\n2,-1\n", "line 2: impact_energy_test_J = '-1'"),
        ("node_number,impact_energy_test_J\n2,nan\n", "line 2: impact_energy_test_J = 'nan'"),
        ("node_number,bending_force_test_N\n2,250\n",  # (no bending in this scope)
         "no measured value for the tests impact at nodes 2, 4"),
    ]

    def test_bad_tables_are_refused_naming_file_and_line(self):
        scope = study.Scope(tests=("impact",), nodes=(2, 4))
        with tempfile.TemporaryDirectory() as d:
            table = os.path.join(d, "mine.csv")
            for text, expected in self.BAD_TABLES:
                with open(table, "w") as f:
                    f.write(text)
                with self.assertRaises(ValueError, msg=text) as ctx:
                    study.table2_measurements(scope, table)
                self.assertIn(table, str(ctx.exception))
                self.assertIn(expected, str(ctx.exception))

    def test_a_node_without_specimen_is_left_out_aloud_and_one_replicate_takes_table2s_scatter(
            self):
        scope = study.Scope(tests=("impact",), nodes=(2, 4))
        with tempfile.TemporaryDirectory() as d:
            table = os.path.join(d, "mine.csv")
            with open(table, "w") as f:
                f.write("node_number,impact_energy_test_J\n2,3.0\n3,9.0\n4,2.0\n4,2.4\n")
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                y, se, _ = study.table2_measurements(scope, table)
        self.assertIn("line 3: node 3 has no simulated specimen (nodes 2, 4)", err.getvalue())
        self.assertEqual(y, [3.0, 2.2])
        # node 2 has one replicate: Table 2's relative scatter at node 2 over sqrt(3)
        rows = [r for r in cases.table2_rows() if r["node_number"] == "2"]
        vals = [float(r["impact_energy_test_J"]) for r in rows]
        m = sum(vals) / len(vals)
        cov = math.sqrt(sum((v - m) ** 2 for v in vals) / (len(vals) - 1)) / m
        self.assertAlmostEqual(se[0], cov / math.sqrt(3) * 3.0, places=12)
        self.assertAlmostEqual(se[1], 0.2, places=12)  # SD 0.2 sqrt(2), over sqrt(2)

    def test_gap_paper_refuses_bad_data_before_any_simulation(self):
        with tempfile.TemporaryDirectory() as d:
            table = os.path.join(d, "mine.csv")
            with open(table, "w") as f:
                f.write("node_number,impact_energy_test_J\n2,abc\n")
            err = io.StringIO()
            with mock.patch.object(study, "Evaluator", side_effect=AssertionError("ran")), \
                    contextlib.redirect_stderr(err), self.assertRaises(SystemExit) as ctx:
                gap.main(["paper", "--data", table, "--out", os.path.join(d, "out")])
        self.assertEqual(ctx.exception.code, 2)
        self.assertIn(f"measured data: {table}, line 2: impact_energy_test_J = 'abc'",
                      err.getvalue())


class CommandLine(unittest.TestCase):
    """Bad arguments stop `stalkdem gap` with exit code 2 and a message naming the option,
    before anything is simulated."""

    def refused(self, argv):
        with tempfile.TemporaryDirectory() as d:
            err = io.StringIO()
            with mock.patch.object(study, "Evaluator", side_effect=AssertionError("ran")), \
                    contextlib.redirect_stderr(err), self.assertRaises(SystemExit) as ctx:
                gap.main(argv + ["--out", os.path.join(d, "out")])
        self.assertEqual(ctx.exception.code, 2, err.getvalue())
        return err.getvalue()

    def test_numbers_out_of_range(self):
        for argv, expected in (
                (["paper", "--crusher-time", "-1"], "--crusher-time: '-1' is not a number > 0"),
                (["paper", "--crusher-time", "nan"], "'nan' is not a number > 0"),
                (["blind", "--per-effect", "0"], "--per-effect: '0' is not a whole number >= 1"),
                (["blind", "--jobs", "0"], "--jobs: '0' is not a whole number >= 1"),
                (["blind", "--jobs", "two"], "--jobs: 'two' is not a whole number"),
                (["blind", "--refine", "-2"], "--refine: '-2' is not a whole number >= -1"),
                (["paper", "--effects", ","], "--effects: no effect named"),
                (["blind", "--realisations", "0"], "--realisations: '0' is not a whole number >= 1"),
                (["blind", "--realisations", "11"], "--realisations: at most 10"),
                (["paper", "--effects", "rate,drag"], "--effects: unknown drag")):
            self.assertIn(expected, self.refused(argv), argv)

    def test_parameter_files(self):
        good = study.baseline_parameters()
        with tempfile.TemporaryDirectory() as d:
            def refused_with(content):
                path = os.path.join(d, "p.json")
                with open(path, "w") as f:
                    f.write(content if isinstance(content, str) else json.dumps(content))
                return self.refused(["blind", "--params", path])
            self.assertIn("expected a JSON object with a 'parameters' table", refused_with("{"))
            self.assertIn("expected a JSON object", refused_with("[1]"))
            self.assertIn("missing gf_pulp", refused_with(
                {"parameters": {k: v for k, v in good.items() if k != "gf_pulp"}}))
            self.assertIn("unknown kn_middle", refused_with(
                {"parameters": dict(good, kn_middle=1.0)}))
            self.assertIn("parameters.rb_pulp = 0, expected a positive number", refused_with(
                {"parameters": dict(good, rb_pulp=0)}))
            self.assertIn("parameters.kn_upper = 'stiff'", refused_with(
                {"parameters": dict(good, kn_upper="stiff")}))
            path = os.path.join(d, "ok.json")
            with open(path, "w") as f:
                json.dump({"parameters": dict(good, kn_upper=2 * good["kn_upper"])}, f)
            self.assertEqual(study.baseline_parameters(path)["kn_upper"], 2 * good["kn_upper"])


class Signatures(unittest.TestCase):
    def test_simulation_noise_pools_relative_differences(self):
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4)]
        y0 = [2.0, 1.0]
        members = [[2.02, 0.99], [1.98, 1.02]]  # relative: +1, -1 / -1, +2 %
        sig, rel = gap.simulation_noise(keys, y0, members)
        expected = math.sqrt((1 + 1 + 1 + 4) * 1e-4 / 4 / 2)
        self.assertAlmostEqual(rel[("impact", "energy")], expected, places=12)
        self.assertAlmostEqual(sig[0], 2.0 * expected, places=12)

    def test_simulation_noise_moderates_each_specimen_towards_the_pool(self):
        # Smyth (2004): (d s^2 + d0 s0^2) / (d + d0) with d = 2 members, d0 = 2. Node 2's own
        # relative variance is (1 + 1) 1e-4 / 2 / 2 = 0.5e-4, node 4's (1 + 4) 1e-4 / 2 / 2 =
        # 1.25e-4, the pool's 0.875e-4.
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4)]
        y0 = [2.0, 1.0]
        members = [[2.02, 0.99], [1.98, 1.02]]
        sig, rel = gap.simulation_noise(keys, y0, members, prior_members=2)
        self.assertAlmostEqual(sig[0], 2.0 * math.sqrt((2 * 0.5 + 2 * 0.875) * 1e-4 / 4), 12)
        self.assertAlmostEqual(sig[1], 1.0 * math.sqrt((2 * 1.25 + 2 * 0.875) * 1e-4 / 4), 12)
        self.assertAlmostEqual(rel[("impact", "energy")], math.sqrt(0.875e-4), places=12)
        # d0 = 0: each specimen's own; a very large d0: the pool.
        own, _ = gap.simulation_noise(keys, y0, members, prior_members=0)
        self.assertAlmostEqual(own[1], math.sqrt(1.25e-4), places=12)
        pooled, _ = gap.simulation_noise(keys, y0, members, prior_members=1e12)
        self.assertAlmostEqual(pooled[1], math.sqrt(0.875e-4), places=9)

    def test_effect_columns_recover_a_linear_response(self):
        scope = study.Scope(tests=("impact",), nodes=(2,), params=("kn_lower",),
                            effects=("rate", "weibull"), noise_members=0)
        y0 = np.array([1.0, 2.0])
        slope = {"rate": np.array([3.0, -1.0]), "weibull": np.array([0.5, 4.0])}
        models = gap.signature_models(scope)
        ys = []
        for m in models:
            y = y0.copy()
            for name, phi in m["effects"].items():
                y = y + slope[name] * phi + (0.7 * phi ** 2 if name == "rate" else 0.0)
            ys.append(y)
        S, noise_at, S_plus, S_minus = gap.effect_columns(scope, ys)
        # The central difference cancels the quadratic term exactly; the one-sided secants
        # carry it, +-0.7 step; weibull is one-sided.
        step = effects.CATALOGUE["rate"].step
        np.testing.assert_allclose(S[:, 0], slope["rate"], rtol=1e-12)
        np.testing.assert_allclose(S_plus[:, 0], slope["rate"] + 0.7 * step, rtol=1e-12)
        np.testing.assert_allclose(S_minus[:, 0], slope["rate"] - 0.7 * step, rtol=1e-12)
        np.testing.assert_allclose(S[:, 1], slope["weibull"], rtol=1e-12)
        np.testing.assert_allclose(S_minus[:, 1], slope["weibull"], rtol=1e-12)
        self.assertEqual(noise_at, len(models))
        self.assertEqual(len(models), 1 + 1 + 2 + 1)  # base, param, two +steps, rate -step

    def test_far_chords_reach_the_plausible_magnitude(self):
        # The same response as above, y = y0 + slope phi + 0.7 phi^2 for rate: the chords to
        # +-plausible carry +-0.7 plausible; weibull (one-sided, linear) has one chord. The
        # far runs come after the noise members, which must not count them as noise.
        scope = study.Scope(tests=("impact",), nodes=(2,), params=("kn_lower",),
                            effects=("rate", "weibull"), noise_members=1, far_chords=True)
        y0 = np.array([1.0, 2.0])
        slope = {"rate": np.array([3.0, -1.0]), "weibull": np.array([0.5, 4.0])}
        models = gap.signature_models(scope)
        self.assertEqual(len(models), 1 + 1 + 2 + 1 + 1 + 3)  # ..., noise, far +rate +weibull -rate
        ys = []
        for m in models:
            y = y0.copy() + (0.01 if m.get("noise_seed") else 0.0)
            for name, phi in m["effects"].items():
                y = y + slope[name] * phi + (0.7 * phi ** 2 if name == "rate" else 0.0)
            ys.append(y)
        _, noise_at, _, _ = gap.effect_columns(scope, ys)
        self.assertEqual(noise_at, 5)
        pos, neg = gap.far_columns(scope, y0, ys[noise_at + scope.noise_members:])
        reach = effects.CATALOGUE["rate"].plausible
        np.testing.assert_allclose(pos[:, 0], slope["rate"] + 0.7 * reach, rtol=1e-12)
        np.testing.assert_allclose(neg[:, 0], slope["rate"] - 0.7 * reach, rtol=1e-12)
        np.testing.assert_allclose(pos[:, 1], slope["weibull"], rtol=1e-12)
        np.testing.assert_allclose(neg[:, 1], slope["weibull"], rtol=1e-12)
        self.assertIsNone(gap.far_columns(scope, y0, []))

    def test_usable_rows_drop_zero_and_nan(self):
        ok = gap.usable_rows([[1.0, 0.0, 2.0, 1.0], [1.0, 1.0, float("nan"), 3.0]])
        self.assertEqual(list(ok), [True, False, False, True])


class BlindTwins(unittest.TestCase):
    def test_magnitudes_lie_in_range_with_the_literature_sign(self):
        scope = study.Scope()
        truths = gap.blind_truths(scope, 3, seed=4)
        singles = [t for t in truths if len(t) == 1]
        self.assertEqual(len(singles), 3 * len(scope.effects))
        for t in singles:
            (name, phi), = t.items()
            e = effects.CATALOGUE[name]
            self.assertGreaterEqual(abs(phi), 0.35 * e.plausible - 1e-12)
            self.assertLessEqual(abs(phi), e.plausible + 1e-12)
            if e.sign:
                self.assertEqual(math.copysign(1, phi), e.sign)
        self.assertEqual(sum(1 for t in truths if not t), 2)
        self.assertEqual(sum(1 for t in truths if len(t) == 2), 2)

    def test_synthetic_noise_has_the_replicate_standard_error(self):
        rng = random.Random(3)
        y_true = [10.0] * 20000
        rse = [0.02] * len(y_true)
        meas, se = gap.synthetic_measurement(y_true, rse, rng)
        dev = np.asarray(meas) - 10.0
        self.assertAlmostEqual(se[0], 0.2, places=12)
        self.assertLess(abs(dev.mean()), 4 * 0.2 / math.sqrt(len(dev)))
        self.assertAlmostEqual(dev.std(), 0.2, delta=0.2 * 0.03)


class Oracle(unittest.TestCase):
    def test_the_oracle_change_survives_the_deck(self):
        # Decks write a magnitude to 6 significant digits: the oracle's relative change must
        # show in the deck (else it would rerun the truth's own folder), and stay a change of
        # 1e-4 of the magnitude (the same physics).
        case = cases.all_cases(nodes=(2,), tests=("bending",))[0]
        rng = random.Random(5)
        truths = [{n: rng.uniform(-1, 1) * e.plausible} for n, e in effects.CATALOGUE.items()
                  for _ in range(50)] + [{}]
        oracles = gap.oracle_models(truths)
        self.assertIsNone(oracles[-1])
        for t, o in zip(truths[:-1], oracles[:-1]):
            (name, phi), = t.items()
            self.assertAlmostEqual(o["effects"][name] / phi, 1.0 + gap.ORACLE_REL, places=12)
            self.assertNotEqual(effects.blocks(case, t), effects.blocks(case, o["effects"]))
            self.assertNotEqual(study.model_id(study.model(effect_magnitudes=t)),
                                study.model_id(o))

    def test_truth_runs_keep_each_oracle_with_its_twin(self):
        # One batch: the truths in order, then the oracles of the twins that have an effect.
        # The fake simulation returns the rate magnitude (0 for a baseline), so each twin's
        # oracle must come back as its own magnitude x (1 + ORACLE_REL).
        sig = {"keep": [True, True]}
        batches = []

        def ev(models):
            batches.append(len(models))
            return [[m["effects"].get("rate", 0.0), float(m.get("noise_seed", 0))]
                    for m in models]
        truths = [{"rate": 0.01}, {}, {"rate": 0.03}, {}]
        y, yo = gap.truth_runs(ev, sig, study.Scope(), truths, True)
        self.assertEqual(batches, [6])
        self.assertEqual([v[0] for v in y], [0.01, 0.0, 0.03, 0.0])
        self.assertIsNone(yo[1])
        self.assertIsNone(yo[3])
        self.assertAlmostEqual(yo[0][0], 0.01 * (1 + gap.ORACLE_REL), places=15)
        self.assertAlmostEqual(yo[2][0], 0.03 * (1 + gap.ORACLE_REL), places=15)
        y2, yo2 = gap.truth_runs(ev, sig, study.Scope(), truths, False)
        self.assertEqual(batches[-1], 4)  # without --oracle the batch is the truths alone
        self.assertEqual((y2, yo2), (y, [None] * 4))

    def test_oracle_lines_count_refits_near_their_floor(self):
        # Twin a: floor 2, refit 3.9 (within twice), alone 5 (not); twin b: floor 1, refit
        # 10, alone 1.5; twin c has no refit and does not count.
        cases_out = [{"G_oracle": 2.0, "G_full": {"effect": 3.9}, "alone": {"G": 5.0}},
                     {"G_oracle": 1.0, "G_full": {"effect": 10.0}, "alone": {"G": 1.5}},
                     {"G_oracle": 7.0}]
        line, = gap.oracle_lines(cases_out, lambda v: float(np.median(v)))
        self.assertIn("median of 2 named cases): G 1.5,", line)
        self.assertIn("against 6.95 after the refit and 3.25 with the effects alone", line)
        self.assertIn("within twice their twin's floor: 1 of 2 (effects alone: 1)", line)
        self.assertEqual(gap.oracle_lines([{"G_full": {"effect": 1.0}}], np.median), [])
        # The oracle's linear verdict: twin a names the same effect at 0.06 against 0.05
        # (+20 %), twin b another effect (not counted in the magnitudes).
        cases_out[0].update(named_linear=["rate"], recovered_linear={"rate": 0.05},
                            oracle_linear={"named": ["rate"], "magnitudes": {"rate": 0.06}})
        cases_out[1].update(named=["rate"], recovered_linear={"rate": 0.05},
                            oracle_linear={"named": ["moisture"], "magnitudes": {}})
        _, line = gap.oracle_lines(cases_out, lambda v: float(np.median(v)))
        self.assertIn("as the twin's in 1 of 2; their linear magnitudes differ by a median 20 %",
                      line)

    def test_the_oracle_twin_carries_the_twin_noise_on_the_oracle_realisation(self):
        # y_twin - y_true is the twin's noise; the oracle's twin is y_oracle plus that noise.
        seen = []

        def diagnose(prob, **kw):
            seen.append(np.array(prob.y_meas))
            return {"verdict": {"status": "effect named", "named": ["rate"],
                                "magnitudes": {"rate": 0.04}}}
        sig = {"keys": [{"test": "impact", "node": 2, "feature": "energy"}] * 2,
               "y0": [1.0, 2.0], "J": [[0.0], [0.0]], "S": [[1.0], [1.0]],
               "param_names": ["kn_lower"], "effect_names": ["rate"], "param_prior_sd": [0.3],
               "effect_ranges": [0.1], "sigma_sim": [0.0, 0.0]}
        with mock.patch.object(gap.ga, "diagnose", diagnose), \
                mock.patch.object(gap, "branched", lambda sig, prob: (prob, {})):
            v = gap.oracle_verdict(sig, [1.0, 2.0], ([1.1, 1.8], [0.1, 0.1]), [1.5, 2.5])
        np.testing.assert_allclose(seen[0], [1.6, 2.3])
        self.assertEqual(v, {"status": "effect named", "named": ["rate"],
                             "magnitudes": {"rate": 0.04}})


class Refine(unittest.TestCase):
    def test_clipped_keeps_the_trust_region_and_a_scatter_non_negative(self):
        # ln-steps beyond +-MAX_LOG_STEP are cut back; weibull (a coefficient of variation,
        # one-sided) is raised from -0.037 to 0, as the deck would refuse it; rate keeps its sign.
        fit = {"dtheta": [2.0, -0.2, -3.0], "phi": [-0.037, -0.02]}
        out = gap.clipped(fit, ["weibull", "rate"])
        np.testing.assert_allclose(out["dtheta"], [gap.MAX_LOG_STEP, -0.2, -gap.MAX_LOG_STEP])
        np.testing.assert_allclose(out["phi"], [0.0, -0.02])
        self.assertEqual(fit["phi"], [-0.037, -0.02])  # the fit itself is left alone

    @staticmethod
    def steeper_world(s, truth):
        """Three impact rows, kn_lower's J = (1, -1, 0) and rate's signature s, whose simulated
        response is 1.4x steeper than s; measured: the effect alone at `truth`, no noise.
        Returns (ev, sig, problem, the models simulated so far)."""
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6)]
        J, s = np.array([[1.0], [-1.0], [0.0]]), np.asarray(s, dtype=float)
        y0 = np.array([10.0, 20.0, 30.0])
        sig = {"keys": keys, "keep": [True] * 3, "param_names": ["kn_lower"],
               "effect_names": ["rate"], "S_plus": s[:, None], "S_minus": s[:, None]}
        simulated = []

        def ev(models):
            simulated.extend(models)
            return [y0 + J[:, 0] * m["params"].get("kn_lower", 0.0) +
                    1.4 * s * m["effects"].get("rate", 0.0) for m in models]

        y = ev([study.model({}, {"rate": truth})])[0]
        simulated.clear()
        prob = ga.GapProblem(keys=keys, y_meas=y, sigma=np.full(3, 0.01), y0=y0, J=J,
                             S=s[:, None], param_names=["kn_lower"], effect_names=["rate"],
                             param_prior_sd=[0.3], effect_ranges=[0.1])
        return ev, sig, prob, simulated

    def test_secant_steps_reach_a_magnitude_the_frozen_slope_misses(self):
        # The response to the effect is 1.4x steeper than its signature says (a fracture
        # response bending away from the finite difference). The linear fit lands at 1.4x the
        # truth; a frozen-slope Gauss-Newton step then at 0.84x (phi + (1.4 t - 1.4 phi));
        # with the secant of the first step the second lands on the truth.
        truth = 0.05
        # s orthogonal to J: the truth needs no retuning
        ev, sig, prob, _ = self.steeper_world([1.0, 1.0, 2.0], truth)
        fit = gap.refine(ev, sig, prob, ["rate"], 1)
        steps = [h["magnitudes"]["rate"] for h in fit["history"]]
        self.assertAlmostEqual(steps[0], 1.4 * truth, places=9)
        self.assertAlmostEqual(steps[1], truth, places=9)
        self.assertAlmostEqual(fit["best"]["magnitudes"]["rate"], truth, places=9)
        self.assertLess(fit["best"]["G"], 1e-12)

    def test_the_effect_alone_keeps_every_simulated_parameter_at_its_calibration(self):
        # As above, but the signature is not orthogonal to J: the joint fit retunes kn_lower
        # (the ridge prior lets it take part of the response), while the truth is the effect
        # alone. held_calibrated() simulates every point with the calibrated parameters and
        # reaches the truth by the secant step.
        truth = 0.05
        ev, sig, prob, simulated = self.steeper_world([1.0, 0.5, 2.0], truth)
        joint = gap.refine(ev, sig, prob, ["rate"], 0)
        self.assertNotEqual(joint["best"]["model"]["params"]["kn_lower"], 0.0)
        simulated.clear()
        fit = gap.refine(ev, sig, gap.held_calibrated(prob), ["rate"], 1)
        self.assertEqual(len(simulated), 2)
        for m in simulated:
            self.assertEqual(m["params"]["kn_lower"], 0.0)
        steps = [h["magnitudes"]["rate"] for h in fit["history"]]
        self.assertAlmostEqual(steps[0], 1.4 * truth, places=9)
        self.assertAlmostEqual(steps[1], truth, places=9)
        self.assertLess(fit["best"]["G"], 1e-12)

    def test_branch_columns_follow_the_sign_of_the_step(self):
        # S_plus is the secant to phi = step. anisotropy is stepped at -0.4, so its S_plus is
        # the phi < 0 branch; rate (step +0.05) keeps S_plus as its phi > 0 branch.
        self.assertLess(effects.CATALOGUE["anisotropy"].step, 0)
        self.assertGreater(effects.CATALOGUE["rate"].step, 0)
        sig = {"effect_names": ["rate", "anisotropy"], "S_plus": [[1.0, 3.0]],
               "S_minus": [[2.0, 4.0]]}
        pos, neg = gap.branch_columns(sig)
        np.testing.assert_array_equal(pos, [[1.0, 4.0]])
        np.testing.assert_array_equal(neg, [[2.0, 3.0]])

    def test_refit_of_a_negative_stepped_effect_takes_its_own_side(self):
        # anisotropy's truth at -0.3 on its simulated side (the secant to -0.4, S_plus); the
        # other side's secant (S_minus) points elsewhere. The refit must use S_plus (until
        # 2026-12-16 it took S_minus for every phi < 0, the wrong side for nodes and anisotropy).
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6)]
        J = np.array([[1.0], [-1.0], [0.0]])
        near, far = np.array([1.0, 1.0, 2.0]), np.array([-1.0, 3.0, 0.5])
        y0 = np.array([10.0, 20.0, 30.0])
        sig = {"keys": keys, "keep": [True] * 3, "param_names": ["kn_lower"],
               "effect_names": ["anisotropy"], "S_plus": near[:, None],
               "S_minus": far[:, None]}
        prob = ga.GapProblem(keys=keys, y_meas=y0 - 0.3 * near, sigma=np.full(3, 0.01),
                             y0=y0, J=J, S=(0.5 * (near + far))[:, None],
                             param_names=["kn_lower"], effect_names=["anisotropy"],
                             param_prior_sd=[0.3], effect_ranges=[0.6])
        np.testing.assert_array_equal(gap.sided(sig, prob, ["anisotropy"]).S[:, 0], near)

    def test_a_fold_chooses_its_branch_on_its_training_rows(self):
        # rate's phi > 0 branch moves node 6 only, its phi < 0 branch node 8 only. Measured:
        # node 6 +3 SD, node 8 -5 SD. All rows call for the phi < 0 branch (Delta chi2 25
        # against 9); with node 8 held out, the training rows call for phi > 0.
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6, 8)]
        pos, neg = np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0])
        sig = {"effect_names": ["rate"], "S_plus": pos[:, None], "S_minus": neg[:, None],
               "S": (0.5 * (pos + neg))[:, None]}
        prob = ga.GapProblem(keys=keys, y_meas=[0.0, 0.0, 3.0, -5.0], sigma=np.ones(4),
                             y0=np.zeros(4), J=[[1.0], [-1.0], [0.0], [0.0]], S=sig["S"],
                             param_names=["kn_lower"], effect_names=["rate"],
                             param_prior_sd=[0.3], effect_ranges=[0.1])
        full, labels = gap.branched(sig, prob)
        self.assertEqual(labels, {"rate": "-"})
        rows = np.array([True, True, True, False])
        np.testing.assert_array_equal(gap.training_problem(sig, full, rows).S[:, 0], pos[rows])

    def test_the_linear_cross_validation_chooses_branches_without_the_held_out_rows(self):
        # rate's phi > 0 branch moves nodes 4 and 8, its phi < 0 branch raises nodes 6 and 8.
        # Measured (in SD): 0, 2, 4, 2. All rows call for phi < 0 (Delta chi2 about 18
        # against 8); without node 6 the rows 2, 4, 8 call for phi > 0 (8 against 4), whose
        # column is 0 at node 6: the fold predicts no change there and scores 4^2 = 16. Had
        # node 6 picked the branch, phi = -2 fitted on node 8 would predict +2: G = 4.
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6, 8)]
        pos, neg = np.array([0.0, 1.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0, -1.0])
        sig = {"effect_names": ["rate"], "S_plus": pos[:, None], "S_minus": neg[:, None],
               "S": (0.5 * (pos + neg))[:, None]}
        prob = ga.GapProblem(keys=keys, y_meas=[0.0, 2.0, 4.0, 2.0], sigma=np.ones(4),
                             y0=np.zeros(4), J=[[1.0], [-1.0], [0.0], [0.0]], S=sig["S"],
                             param_names=["kn_lower"], effect_names=["rate"],
                             param_prior_sd=[0.3], effect_ranges=[0.1])
        full, labels = gap.branched(sig, prob)
        self.assertEqual(labels, {"rate": "-"})

        def node6(d):
            folds = d["how_far"]["cross_validation"]["leave_one_node_out"]["folds"]
            return next(f for f in folds if f["held_out"] == "node 6")["G_effect"]
        leaky = ga.diagnose(full)
        self.assertEqual(leaky["verdict"]["named"], ["rate"])
        self.assertAlmostEqual(node6(leaky), 4.0, places=9)
        fair = ga.diagnose(full, fold_signatures=gap.fold_branches(sig, full))
        self.assertAlmostEqual(node6(fair), 16.0, places=9)
        self.assertEqual(fair["verdict"], leaky["verdict"])  # the naming is not touched

    def test_a_far_chord_chosen_by_the_naming_stays_in_the_refit(self):
        # rate's chord to +plausible (far) fits the data, its secant to +step (near) does not:
        # branched() takes the far chord ("+1") and the refit's sided() keeps it.
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6)]
        near, far = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 1.0])
        sig = {"effect_names": ["rate"], "S_plus": near[:, None], "S_minus": near[:, None],
               "S": near[:, None], "S_far_pos": far[:, None], "S_far_neg": near[:, None]}
        prob = ga.GapProblem(keys=keys, y_meas=[10.0, 20.5, 30.5], sigma=np.full(3, 0.01),
                             y0=[10.0, 20.0, 30.0], J=[[0.0], [0.0], [1e-9]], S=sig["S"],
                             param_names=["kn_lower"], effect_names=["rate"],
                             param_prior_sd=[0.3], effect_ranges=[0.1])
        chosen, labels = gap.branched(sig, prob)
        self.assertEqual(labels, {"rate": "+1"})
        np.testing.assert_array_equal(gap.sided(sig, chosen, ["rate"]).S[:, 0], far)

    def test_refits_hold_a_scatter_on_its_bound(self):
        # The measurement lies on the negative side of weibull's signature (a scatter cannot
        # be negative): every simulated point must keep weibull at 0 with the parameters
        # refitted given it, i.e. the tuning-only point, not the free fit's parameters.
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6)]
        J = np.array([[1.0], [-1.0], [0.0]])
        s = np.array([1.0, 2.0, 2.0])  # not orthogonal to J: the free fit moves theta too
        y0 = np.array([10.0, 20.0, 30.0])
        sig = {"keys": keys, "keep": [True] * 3, "param_names": ["kn_lower"],
               "effect_names": ["weibull"], "S_plus": s[:, None], "S_minus": s[:, None]}
        seen = []

        def ev(models):
            seen.extend(models)
            return [y0 + J[:, 0] * m["params"].get("kn_lower", 0.0)
                    + s * m["effects"].get("weibull", 0.0) for m in models]

        prob = ga.GapProblem(keys=keys, y_meas=y0 - 0.05 * s, sigma=np.full(3, 0.01), y0=y0,
                             J=J, S=s[:, None], param_names=["kn_lower"],
                             effect_names=["weibull"], param_prior_sd=[0.3],
                             effect_ranges=[0.5],
                             nonnegative_effects=gap.one_sided(["weibull"]))  # as problem()
        self.assertLess(ga.linear_fit(prob, ["weibull"], nonnegative=[])["phi"][0], 0.0)
        tuning = ga.linear_fit(prob, [])["dtheta"][0]
        gap.refine(ev, sig, prob, ["weibull"], 1)
        self.assertEqual(len(seen), 2)
        for m in seen:
            self.assertEqual(m["effects"]["weibull"], 0.0)
            self.assertAlmostEqual(m["params"]["kn_lower"], tuning, places=9)


class BlindStatus(unittest.TestCase):
    def test_status_follows_the_effects_the_staged_naming_kept(self):
        # The linear verdict names two effects; the full-simulation stage keeps one. The
        # case's status must then say "effect named" (the 2026-12-15 campaign said
        # "effects named" for such twins).
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6)]
        sig = {"keys": keys, "keep": [True] * 3, "y0": [10.0, 20.0, 30.0],
               "J": [[1.0], [-1.0], [0.0]], "S": [[1.0, 0.0], [1.0, 1.0], [2.0, 1.0]],
               "S_plus": [[1.0, 0.0], [1.0, 1.0], [2.0, 1.0]],
               "S_minus": [[1.0, 0.0], [1.0, 1.0], [2.0, 1.0]], "sigma_sim": [0.0] * 3, "param_names": ["kn_lower"],
               "effect_names": ["rate", "moisture"], "param_prior_sd": [0.3],
               "effect_ranges": [0.1, 0.1]}
        verdict = {"verdict": {"named": ["rate", "moisture"], "status": "effects named",
                               "reason": "", "magnitudes": {"rate": 0.05, "moisture": 0.01},
                               "magnitude_se": {"rate": 0.01, "moisture": 0.02},
                               "magnitude_se_scaled": {"rate": 0.03, "moisture": 0.06},
                               "se_scale_factor": 3.0},
                   "how_far": {"heldout_shrinkage": 0.5, "pooled_heldout": {}},
                   "which": {"effects": [{"effect": "rate", "projected_norm": 10.0},
                                         {"effect": "moisture", "projected_norm": 1.0}]}}
        fit = {"best": {"magnitudes": {"rate": 0.05}, "G": 1.0}, "history": [{"G": 1.0}]}
        with mock.patch.object(gap.ga, "diagnose", return_value=verdict), \
                mock.patch.object(gap, "staged_naming", return_value=(["rate"], fit, [])), \
                mock.patch.object(gap, "refine", return_value=fit):
            y_true = [10.5, 20.5, 31.0]
            measured = gap.synthetic_measurement(y_true, [0.01] * 3, random.Random(1))
            case = gap.blind_case(None, sig, {"rate": 0.05}, y_true, measured, 1,
                                  y_oracle=[y + 2 * s for y, s in zip(measured[0], measured[1])])
        self.assertAlmostEqual(case["G_oracle"], 4.0, places=9)  # z = 2 on every row
        self.assertEqual(case["named"], ["rate"])
        self.assertEqual(case["named_linear"], ["rate", "moisture"])
        self.assertEqual(case["status"], "effect named")
        # The linear verdict's uncertainty travels with the case (interval_coverage).
        self.assertEqual(case["recovered_linear_se_scaled"], {"rate": 0.03, "moisture": 0.06})
        self.assertEqual(case["recovered_linear_se"]["moisture"], 0.02)
        self.assertEqual(case["se_scale_factor"], 3.0)
        # Both refits (mocked alike) fit equally well: the effect alone, with fewer
        # parameters, is preferred.
        self.assertEqual(case["preferred"]["refit"], "alone")

    def test_the_preferred_refit_counts_the_measured_rows_only(self):
        # 4 rows, one unmeasured: n = 3. 1 parameter + 1 effect against 1 effect, so the
        # retuning must lower chi2 = n G by ln n. G 1.0 against 1.355: 3 x 0.355 = 1.065 <
        # ln 3 = 1.099, the effect alone (counting the unmeasured row, 4 x 0.355 = 1.42 >
        # ln 4 = 1.386 would pick the joint refit). Against 1.45: 1.35 > 1.099, joint.
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6, 8)]
        sig = {"keys": keys, "y0": [10.0, 20.0, 30.0, 40.0], "J": [[1.0]] * 4,
               "S": [[1.0]] * 4, "sigma_sim": [0.0] * 4, "param_names": ["kn_lower"],
               "effect_names": ["rate"], "param_prior_sd": [0.3], "effect_ranges": [0.1]}
        prob = gap.problem(sig, [10.5, 20.5, 31.0, float("nan")], [0.1] * 4)
        fit = lambda g, phi: {"best": {"G": g, "magnitudes": {"rate": phi}}}
        got = gap.preferred(prob, fit(1.0, 0.05), fit(1.355, 0.04))
        self.assertEqual((got["n"], got["refit"], got["magnitudes"]), (3, "alone", {"rate": 0.04}))
        self.assertAlmostEqual(got["delta_bic"], 3 * 1.0 + math.log(3) - 3 * 1.355)
        got = gap.preferred(prob, fit(1.0, 0.05), fit(1.45, 0.04))
        self.assertEqual((got["refit"], got["G"]), ("joint", 1.0))

    def test_preferred_lines_count_each_refit_on_the_same_cases(self):
        # rate 0.05: joint 0.05 (within), alone 0.03 (not); preferred alone: not within.
        # moisture 0.08: joint 0.04 (not), alone 0.08 (within); preferred alone: within.
        # The linear stage: rate 0.055 and moisture 0.09 (both within).
        cases_out = [{"true": ["rate"], "true_magnitude": {"rate": 0.05},
                      "named": ["rate"], "recovered": {"rate": 0.05},
                      "recovered_linear": {"rate": 0.055},
                      "alone": {"magnitudes": {"rate": 0.03}},
                      "preferred": {"refit": "alone", "G": 2.0, "magnitudes": {"rate": 0.03}}},
                     {"true": ["moisture"], "true_magnitude": {"moisture": 0.08},
                      "named": ["moisture"], "recovered": {"moisture": 0.04},
                      "recovered_linear": {"moisture": 0.09},
                      "alone": {"magnitudes": {"moisture": 0.08}},
                      "preferred": {"refit": "alone", "G": 4.0,
                                    "magnitudes": {"moisture": 0.08}}},
                     {"true": [], "true_magnitude": {}, "named": []}]
        pct = lambda x: "n/a" if x is None else f"{100 * x:.0f} %"
        line, = gap.preferred_lines(cases_out, lambda v: float(np.median(v)), pct)
        self.assertIn("median of 2): the effects alone in 2 of 2, G 3", line)
        self.assertIn("within 25 %: 50 % of these cases' hidden effects (tuning + effects 50 %, "
                      "effects alone 50 %, the linear stage 100 %)", line)
        self.assertEqual(gap.preferred_lines(cases_out[2:], None, pct), [])

    def test_magnitude_counts_the_linear_verdict_and_each_refit(self):
        # The cases of the test above with full simulations (G_full marks a refitted case):
        # linear 2 of 2, joint 1 of 2, alone 1 of 2, preferred 1 of 2; linear-only: 1 key.
        cases_out = [{"true": ["rate"], "true_magnitude": {"rate": 0.05},
                      "recovered": {"rate": 0.05}, "recovered_linear": {"rate": 0.055},
                      "G_full": {}, "alone": {"magnitudes": {"rate": 0.03}},
                      "preferred": {"magnitudes": {"rate": 0.03}}},
                     {"true": ["moisture"], "true_magnitude": {"moisture": 0.08},
                      "recovered": {"moisture": 0.04}, "recovered_linear": {"moisture": 0.09},
                      "G_full": {}, "alone": {"magnitudes": {"moisture": 0.08}},
                      "preferred": {"magnitudes": {"moisture": 0.08}}}]
        self.assertEqual(gap.magnitude_counts(cases_out),
                         {"linear": 1.0, "tuning + effects refit": 0.5, "effects alone": 0.5,
                          "preferred refit": 0.5})
        linear_only = [{k: v for k, v in c.items()
                        if k not in ("G_full", "alone", "preferred")} for c in cases_out]
        for c in linear_only:
            c["recovered"] = c["recovered_linear"]
        self.assertEqual(gap.magnitude_counts(linear_only), {"linear": 1.0})

    def test_a_second_effect_must_stand_at_twice_its_se_times_s(self):
        # Refitted second effect at 0.03 with a plain SE 0.01 (3 SE) but SE x S 0.02 (1.5):
        # rejected, however much the full-simulation chi2 drops; at S = 1 it is kept.
        keys = [{"test": "impact", "node": n, "feature": "energy"} for n in (2, 4, 6)]
        sig = {"keys": keys, "y0": [10.0, 20.0, 30.0], "J": [[1.0], [-1.0], [0.0]],
               "S": [[1.0, 0.0], [1.0, 1.0], [2.0, 1.0]], "sigma_sim": [0.0] * 3,
               "param_names": ["kn_lower"], "effect_names": ["rate", "moisture"],
               "param_prior_sd": [0.3], "effect_ranges": [0.1, 0.1]}
        prob = gap.problem(sig, [10.5, 20.5, 31.0], [0.1] * 3)
        first = {"best": {"G": 50.0, "y": [10.4, 20.4, 30.9], "magnitudes": {"rate": 0.05}},
                 "history": []}
        trial = {"best": {"G": 1.0, "y": [10.5, 20.5, 31.0],
                          "magnitudes": {"rate": 0.05, "moisture": 0.03}}, "history": []}
        linear = {"verdict": {"named": ["rate"]}}
        for scaled, kept in ((0.02, False), (0.01, True)):
            at_refit = {"verdict": {"status": "effect named", "named": ["moisture"],
                                    "reason": "", "magnitude_se": {"moisture": 0.01},
                                    "magnitude_se_scaled": {"moisture": scaled}}}
            with mock.patch.object(gap, "refine", side_effect=[first, trial]), \
                    mock.patch.object(gap, "branched", return_value=(prob, {})), \
                    mock.patch.object(gap.ga, "diagnose", return_value=at_refit):
                named, _, stages = gap.staged_naming(None, sig, prob, linear, 1)
            self.assertEqual(stages[-1]["kept"], kept, scaled)
            self.assertEqual(named, ["rate", "moisture"] if kept else ["rate"])
            self.assertAlmostEqual(stages[-1]["magnitude_over_se"], 0.03 / scaled)

    def test_coverage_lines_count_both_intervals(self):
        # rate: z = 1 plain (held), 0.5 scaled; moisture: z = -3 plain, -1 scaled.
        cases_out = [{"true_magnitude": {"rate": 0.05}, "recovered_linear": {"rate": 0.06},
                      "recovered_linear_se": {"rate": 0.01},
                      "recovered_linear_se_scaled": {"rate": 0.02}},
                     {"true_magnitude": {"moisture": 0.08}, "recovered_linear": {"moisture": 0.05},
                      "recovered_linear_se": {"moisture": 0.01},
                      "recovered_linear_se_scaled": {"moisture": 0.03}}]
        line, = gap.coverage_lines(cases_out)
        self.assertIn("for 1 of 2 named hidden effects (RMS z 2.2)", line)
        self.assertIn("(Birge 1932): 2 of 2 (RMS z 0.79)", line)
        self.assertEqual(gap.coverage_lines([{"true_magnitude": {}}]), [])


class Scheduling(unittest.TestCase):
    """The evaluator's job slots, its one run per case folder, its longest-first order and
    the blind twins side by side: only when runs start may change, never a result."""

    SCOPE = study.Scope(tests=("impact",), nodes=(2, 4, 6, 8))

    def fake_runs(self, wall):
        """A stand-in for runner.run_case: it records how many run at once, the order runs
        start and how often each folder/case ran; a case that ran before is 'reused', as a
        finished result.json would be. Its value depends on the model and the case only."""
        lock, state = threading.Lock(), {"now": 0, "most": 0, "starts": [], "runs": {}}

        def run_case(case, params, res, root, stalkdem, extra=""):
            key = (root, case.name)
            with lock:
                if key in state["runs"]:
                    return {"test": "impact", "energy_consumed": state["runs"][key],
                            "reused": True}
                state["now"] += 1
                state["most"] = max(state["most"], state["now"])
                state["starts"].append(case.node)
            time.sleep(0.03)
            value = case.node + 1e-9 * params["kn_lower"]
            with lock:
                state["now"] -= 1
                state["runs"][key] = value
            return {"test": "impact", "energy_consumed": value, "wall_s": wall[case.node]}
        return run_case, state

    def evaluator(self, jobs, wall):
        run_case, state = self.fake_runs(wall)
        patch = mock.patch.object(study.runner, "run_case", run_case)
        patch.start()
        self.addCleanup(patch.stop)
        d = tempfile.mkdtemp()
        self.addCleanup(shutil.rmtree, d)
        return study.Evaluator(self.SCOPE, d, jobs=jobs, stalkdem="stalkdem",
                               log=lambda *a: None), state

    def test_batches_in_flight_share_the_slots_and_run_a_case_once(self):
        ev, state = self.evaluator(2, {2: 1.0, 4: 1.0, 6: 1.0, 8: 1.0})
        models = [study.model({"kn_lower": 0.1 * k}) for k in range(3)]
        asked = [models[0], models[1], models[0], models[2], models[1], models[0]]
        with cf.ThreadPoolExecutor(max_workers=len(asked)) as pool:
            got = list(pool.map(lambda m: ev([m])[0], asked))
        self.assertEqual(state["most"], 2)  # two slots, both used
        self.assertEqual(len(state["starts"]), 12)  # 3 models x 4 cases, each run once
        self.assertEqual(ev.simulations, 12)
        alone, _ = self.evaluator(1, {2: 1.0, 4: 1.0, 6: 1.0, 8: 1.0})
        self.assertEqual(got, [alone([m])[0] for m in asked])  # as one batch after another
        self.assertEqual(len({tuple(y) for y in got}), 3)

    def test_model_json_is_written_once_and_whole(self):
        # Six threads record the same model at once: one complete model.json, no temporary
        # file left, and a later batch does not write it again.
        ev, _ = self.evaluator(2, {2: 1.0, 4: 1.0, 6: 1.0, 8: 1.0})
        m = study.model({"kn_lower": 0.1})
        with cf.ThreadPoolExecutor(max_workers=6) as pool:
            list(pool.map(lambda _: ev._record([m]), range(6)))
        folder = ev._folder(m)
        with open(os.path.join(folder, "model.json")) as f:
            self.assertEqual(json.load(f), m)
        self.assertEqual(os.listdir(folder), ["model.json"])
        with mock.patch.object(study.os, "replace") as replace:
            ev._record([m])
        replace.assert_not_called()

    def test_the_longest_cases_start_first_once_timed(self):
        # Graham's longest-processing-time rule: node 6 took longest, then 2, 8, 4.
        ev, state = self.evaluator(1, {2: 5.0, 4: 1.0, 6: 9.0, 8: 3.0})
        ev([study.model({"kn_lower": 0.1})])
        self.assertEqual(state["starts"], [2, 4, 6, 8])  # nothing timed yet: deck order
        ev([study.model({"kn_lower": 0.2})])
        self.assertEqual(state["starts"][4:], [6, 2, 8, 4])

    def test_blind_twins_side_by_side_keep_their_order(self):
        lock, state = threading.Lock(), {"now": 0, "most": 0}

        def blind_case(ev, sig, truth, y_true, measured, check_full, y_oracle=None):
            with lock:
                state["now"] += 1
                state["most"] = max(state["most"], state["now"])
            time.sleep(0.02 * (5 - truth["i"]))  # the first twins take longest
            with lock:
                state["now"] -= 1
            return {"i": truth["i"], "status": "", "named": [], "recovered": {}}

        truths = [{"i": i} for i in range(5)]
        args = mock.Mock(out="unused", refine=1)
        for comm, most in ((None, 5), (object(), 1)):  # under MPI: one twin at a time
            ev = mock.Mock(comm=comm, jobs=2, root=False)
            state["most"] = 0
            with mock.patch.object(gap, "blind_case", blind_case):
                out = gap.blind_cases(ev, {}, truths, [None] * 5, [None] * 5, args)
            self.assertEqual([c["i"] for c in out], list(range(5)))
            self.assertEqual(state["most"], most)


if __name__ == "__main__":
    unittest.main()


class Realisations(unittest.TestCase):
    """--realisations K: a model with a scatter is the mean over K realisations of its
    random field (seeds 1..K, a twin's 11..10+K), their SD joins the noise; K = 1 (the
    default) asks for exactly the runs and model hashes it did before."""

    SCOPE = study.Scope(tests=("impact",), nodes=(2, 4), realisations=3)

    def test_the_seed_reaches_a_scatter_deck_only(self):
        case = cases.Case("impact", 2, 1)
        plain = effects.blocks(case, {"weibull": 0.3})
        self.assertEqual(effects.blocks(case, {"weibull": 0.3}, 1), plain)
        self.assertEqual(effects.blocks(case, {"weibull": 0.3}, 12), plain + "seed = 12\n")
        self.assertNotIn("seed", effects.blocks(case, {"rate": 0.05}, 12))
        self.assertEqual(effects.blocks(case, {"weibull": 0}, 12), "")

    def test_which_runs_a_model_is_the_mean_of(self):
        w = study.model(effect_magnitudes={"weibull": 0.3})
        self.assertEqual(study.realisations(w, 1), [w])
        rate = study.model(effect_magnitudes={"rate": 0.05}, realisations_from=10)
        self.assertEqual(study.realisations(rate, 3), [study.model(effect_magnitudes={"rate": 0.05})])
        self.assertEqual(study.realisations(w, 3), [w, dict(w, scatter_seed=2), dict(w, scatter_seed=3)])
        twin = study.model(effect_magnitudes={"weibull": 0.3}, realisations_from=10)
        self.assertEqual([r["scatter_seed"] for r in study.realisations(twin, 3)], [11, 12, 13])
        self.assertTrue(all("realisations_from" not in r for r in study.realisations(twin, 3)))

    def evaluator(self, scope):
        def run_case(case, params, res, root, stalkdem, extra=""):
            seed = int(extra.split("seed = ")[1].split()[0]) if "seed = " in extra else 1
            return {"test": "impact", "energy_consumed": case.node + 10.0 * seed}
        patch = mock.patch.object(study.runner, "run_case", run_case)
        patch.start()
        self.addCleanup(patch.stop)
        d = tempfile.mkdtemp()
        self.addCleanup(shutil.rmtree, d)
        return study.Evaluator(scope, d, jobs=2, stalkdem="stalkdem", log=lambda *a: None)

    def test_mean_and_spread_over_the_realisations(self):
        ev = self.evaluator(self.SCOPE)
        w = study.model(effect_magnitudes={"weibull": 0.3})
        twin = study.model(effect_magnitudes={"weibull": 0.3}, realisations_from=10)
        base = study.model()
        y = ev([w, twin, base])
        self.assertEqual(y[0], [2 + 20.0, 4 + 20.0])  # seeds 1, 2, 3: 10, 20, 30 -> 20
        self.assertEqual(y[1], [2 + 120.0, 4 + 120.0])  # seeds 11, 12, 13
        self.assertEqual(y[2], [2 + 10.0, 4 + 10.0])  # no scatter: one run, seed 1
        self.assertEqual(ev.spread[study.model_id(w)], [10.0, 10.0])
        self.assertNotIn(study.model_id(base), ev.spread)
        self.assertEqual(ev.simulations, 2 * (3 + 3 + 1))
        one = self.evaluator(dataclasses.replace(self.SCOPE, realisations=1))
        self.assertEqual(one([w]), [[12.0, 14.0]])
        self.assertEqual(one.spread, {})

    def test_the_noise_of_a_mean_of_k(self):
        spread_of = {study.model_id(study.model(effect_magnitudes={"weibull": 0.3})): [2.0, 0.0, 1.0],
                     study.model_id(study.model(effect_magnitudes={"weibull": 0.5})): [0.0, 2.0, 1.0]}
        ev = mock.Mock(spread=spread_of)
        scope = dataclasses.replace(self.SCOPE, effects=("weibull",))
        keep = [True, False, True]
        got = gap.realisation_noise(gap.scatter_spread(ev, scope, keep))
        self.assertEqual(len(got), 2)
        self.assertAlmostEqual(got[0], math.sqrt(2.0 / 3), places=12)  # mean var 2, / K
        self.assertAlmostEqual(got[1], math.sqrt(1.0 / 3), places=12)
        one = dataclasses.replace(scope, realisations=1)
        self.assertIsNone(gap.realisation_noise(gap.scatter_spread(ev, one, keep)))
        sig = {"keys": [{}, {}], "y0": [1.0, 1.0], "J": [[0.0], [0.0]], "S": [[1.0], [1.0]],
               "param_names": ["kn_lower"], "effect_names": ["weibull"], "param_prior_sd": [0.3],
               "effect_ranges": [0.5], "sigma_sim": [0.3, 0.4], "sigma_realisation": [0.4, 0.3]}
        self.assertEqual(list(gap.problem(sig, [1.0, 1.0], [0.1, 0.1]).sigma_sim), [0.5, 0.5])
        del sig["sigma_realisation"]
        self.assertEqual(list(gap.problem(sig, [1.0, 1.0], [0.1, 0.1]).sigma_sim), [0.3, 0.4])

    def test_a_twin_mean_carries_its_standard_error(self):
        y_true, rse = [100.0, 200.0], [0.01, 0.02]
        plain = gap.synthetic_measurement(y_true, rse, random.Random(5))
        mean = gap.synthetic_measurement(y_true, rse, random.Random(5), [6.0, 0.0], 4)
        self.assertEqual(mean[0], plain[0])  # the bench's noise: the same draw
        self.assertEqual(plain[1], [1.0, 4.0])
        self.assertAlmostEqual(mean[1][0], math.hypot(1.0, 3.0), places=12)
        self.assertEqual(mean[1][1], 4.0)

    def test_twins_keep_their_hashes_at_one_realisation(self):
        truths = [{"weibull": 0.3}, {}, {"rate": 0.05}]
        one = gap.truth_models(truths, dataclasses.replace(self.SCOPE, realisations=1))
        self.assertEqual(one[0], study.model(effect_magnitudes={"weibull": 0.3}))
        self.assertEqual(one[2], study.model(effect_magnitudes={"rate": 0.05}))
        three = gap.truth_models(truths, self.SCOPE)
        self.assertEqual(three[0]["realisations_from"], gap.TWIN_REALISATIONS_FROM)
        self.assertEqual(three[1], one[1])  # a baseline's noise member: no scatter effect
        self.assertEqual(gap.oracle_models(truths, 10)[0]["realisations_from"], 10)


class ScatterAgainstReplicates(unittest.TestCase):
    """A scatter makes specimens differ by itself, so the measured replicate scatter bounds
    its magnitude (gap_analysis.scatter_consistency), worked out here by hand."""

    def test_the_scatter_sd_between_and_beyond_its_chords(self):
        chords = [(0.3, [0.03, 0.06]), (0.5, [0.05, 0.03])]
        for c, expected in ((0.0, [0, 0]), (0.15, [0.015, 0.03]), (0.4, [0.04, 0.045]),
                            (0.7, [0.05, 0.03])):  # held at the last chord beyond it
            np.testing.assert_allclose(ga.scatter_sd_at(chords, c), expected, atol=1e-15)

    def test_a_measured_scatter_smaller_than_the_scatter_alone_refutes_it(self):
        # One row: 3 replicates with SD 0.5 about a mean of 100; the scatter makes 8 % x c
        # up to its chord at 0.5 (4 realisations). F(2, 3) has the CDF 1 - (1 + 2x/3)^-1.5,
        # and with one row Fisher's combined p is that row's: at c >= 0.5, x = (0.5 / 4)^2.
        def cdf(x):
            return 1 - (1 + 2 * x / 3) ** -1.5
        chords = [(0.5, [0.04, 0.5])]
        args = ([100.0, 50.0], [0.5, float("nan")], [3, 0])
        got = ga.scatter_consistency(chords, 4, *args, 0.8)
        self.assertAlmostEqual(got["p"], cdf((0.5 / 4) ** 2), places=10)
        self.assertTrue(got["refuted"])  # p = 0.0154
        self.assertEqual(got["rows"], [0])  # the row without replicates is left out
        low = ga.scatter_consistency(chords, 4, *args, 0.25)
        self.assertAlmostEqual(low["p"], cdf((0.5 / 2) ** 2), places=10)
        self.assertFalse(low["refuted"])
        # p = 0.05 where 1 + 2x/3 = 0.95^(-2/3): x = 0.05217, c = 0.005 / (0.08 sqrt(x)) =
        # 0.2736; the grid steps by 0.005.
        self.assertAlmostEqual(got["max_consistent"], 0.27, places=12)
        # Two rows: Fisher's -2 (ln p1 + ln p2) on 4 dof, chi2_4 sf(X) = exp(-X/2)(1 + X/2).
        two = ga.scatter_consistency([(0.5, [0.04, 0.04])], 4, [100.0, 100.0], [0.5, 2.0],
                                     [3, 3], 0.5)
        p1, p2 = cdf((0.5 / 4) ** 2), cdf((2.0 / 4) ** 2)
        x = -2 * (math.log(p1) + math.log(p2))
        self.assertAlmostEqual(two["p"], math.exp(-x / 2) * (1 + x / 2), places=10)

    def test_the_paper_replicates_and_the_signature_spreads(self):
        scope = study.Scope(tests=("bending",), nodes=(2,))
        sig = {"keep": [True] * 6}
        sd, n = gap.replicate_scatter(scope, sig)
        self.assertEqual(n, [3, 0, 0, 0, 0, 0])  # the peak only: Table 2 measures no curve
        self.assertAlmostEqual(sd[0], float(np.std([242, 255, 259], ddof=1)), places=12)
        self.assertTrue(all(math.isnan(v) for v in sd[1:]))
        real = dataclasses.replace(scope, realisations=4)
        ev = mock.Mock(spread={study.model_id(study.model(effect_magnitudes={"weibull": 0.3})):
                               [2.0, 4.0, 9.0]})
        got = gap.scatter_spread(ev, real, [True, False, True])
        self.assertEqual(got, {"weibull": {"chords": [[0.3, [2.0, 9.0]]], "realisations": 4}})
        rel = gap.relative_chords(got["weibull"], [10.0, -20.0])
        self.assertEqual(rel[0][0], 0.3)
        np.testing.assert_allclose(rel[0][1], [0.2, 0.45], rtol=1e-15)
        self.assertEqual(gap.scatter_spread(ev, scope, [True, False, True]), {})

    def test_the_report_section(self):
        keys = [{"test": "bending", "node": 2}, {"test": "impact", "node": 6}]
        check = {"weibull": ga.scatter_consistency([(0.5, [0.04, 0.0])], 4, [100.0, 3.0],
                                                   [0.5, 0.1], [3, 3], 0.8)}
        text = gap.scatter_md(check, keys)
        self.assertIn("`weibull` at its linear magnitude +0.8: p = 0.0154 (refuted)", text)
        self.assertIn("allow (p >= 0.05): 0.27.", text)
        self.assertIn("| bending node 2 | 0.5 % | 4.0 % | 0.015 |", text)
        self.assertNotIn("impact node 6", text)  # the scatter moves nothing there
        loose = {"weibull": dict(check["weibull"], max_consistent=1.0)}
        self.assertIn("1 (the end of the scan)", gap.scatter_md(loose, keys))
        self.assertEqual(gap.scatter_md({}, keys), "")
