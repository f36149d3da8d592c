#!/usr/bin/python3
"""Tests of postproc/gap_analysis.py on synthetic LINEAR problems with known answers.

The synthetic world (seeded): n = 40 observables (impact / bending / compression x nodes
2, 4, 6, 8 x three features, plus four crusher features without a node), p = 4 parameters and
k = 5 effect signatures, built in whitened units and then scaled by a random sigma per
observable (so whitening is exercised):
  distinct_a, distinct_b  random signatures (well identifiable)
  tuning_like             an exact combination of J's columns (pure parameter tuning)
  twin_1, twin_2          nearly collinear (twin_2 = twin_1 + 3 % noise, |cos| ~ 0.999)
"Reality" is y0 + J dtheta + S phi + sigma * N(0, 1). Injected magnitudes are set from the
PLAIN projected norm |(I - P_J) s| computed here with numpy's QR (independently of the module):
phi = A / |s_perp| puts the effect A noise SDs outside what tuning can absorb.

Expected answers that do not come from the code under test:
  * a closed-form 3 x 1 problem (projection, magnitude, SE, Delta chi2, ridge variant),
  * Holm's step-down procedure on three p-values worked by hand,
  * group means of |z| and the confusion-matrix counts worked by hand,
  * statistical properties: false-alarm rate of pure noise, recovery within 3 SE, coverage of
    the 95 % intervals when the noise is understated, ...
Runs in a few seconds.
"""

import dataclasses
import json
import math
import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))

import gap_analysis as ga  # noqa: E402

PARAMS = ["kn_lower", "kn_upper", "sc_lower", "sc_upper"]
EFFECTS = ["distinct_a", "distinct_b", "tuning_like", "twin_1", "twin_2"]
TUNE_COMBO = np.array([0.6, -0.4, 0.3, 0.5])  # tuning_like = J_w @ TUNE_COMBO
SPIKE_ROW = 37  # a crusher observable


def make_keys():
    keys = [{"test": t, "node": node, "feature": f}
            for t in ("impact", "bending", "compression") for node in (2, 4, 6, 8)
            for f in ("peak", "k0", "energy")]
    keys += [{"test": "crusher", "node": None, "feature": f}
             for f in ("value", "d_peak", "drop", "roughness")]
    return keys


KEYS = make_keys()
N = len(KEYS)


class World:
    """The fixed synthetic linearisation; ``zero_row`` removes one observable from J and S."""

    def __init__(self, zero_row=None, prior_sd=1.0):
        rng = np.random.default_rng(2024)
        self.sigma = rng.uniform(0.5, 2.0, N)
        self.jw = rng.normal(size=(N, len(PARAMS)))
        self.sw = rng.normal(size=(N, len(EFFECTS)))
        self.sw[:, 2] = self.jw @ TUNE_COMBO
        self.sw[:, 4] = self.sw[:, 3] + 0.03 * rng.normal(size=N)
        if zero_row is not None:
            self.jw[zero_row] = 0.0
            self.sw[zero_row] = 0.0
        self.J = self.sigma[:, None] * self.jw
        self.S = self.sigma[:, None] * self.sw
        self.y0 = rng.normal(100.0, 10.0, N)
        self.prior_sd = None if prior_sd is None else np.full(len(PARAMS), prior_sd)
        q, _ = np.linalg.qr(self.jw)
        self.s_perp = self.sw - q @ (q.T @ self.sw)  # plain (I - P_J) s, whitened

    def phi_for(self, effect, n_sigma):
        """Magnitude that puts ``effect`` n_sigma noise SDs outside the span of J."""
        return n_sigma / np.linalg.norm(self.s_perp[:, EFFECTS.index(effect)])

    def observe(self, seed, tune=0.0, effects=None, spike=0.0):
        """Measured means: y0 + J dtheta + S phi (+ spike) + noise; dtheta is ``tune`` when
        that is a vector, else drawn from N(0, tune^2)."""
        rng = np.random.default_rng(seed)
        y = self.y0 + self.sigma * rng.normal(size=N)
        if np.ndim(tune):
            y = y + self.J @ np.asarray(tune)
        elif tune:
            y = y + self.J @ rng.normal(0.0, tune, len(PARAMS))
        for name, phi in (effects or {}).items():
            y = y + self.S[:, EFFECTS.index(name)] * phi
        y[SPIKE_ROW] += spike * self.sigma[SPIKE_ROW]
        return y

    def problem(self, y_meas):
        return ga.GapProblem(keys=KEYS, y_meas=y_meas, sigma=self.sigma, y0=self.y0, J=self.J,
                             S=self.S, param_names=PARAMS, effect_names=EFFECTS,
                             param_prior_sd=self.prior_sd,
                             effect_ranges=np.full(len(EFFECTS), 2.0))


WORLD = World()


def effect_row(d, name):
    return next(e for e in d["which"]["effects"] if e["effect"] == name)


class CommonChecks(unittest.TestCase):
    def check_common(self, d):
        """Invariants of every diagnosis: tuning_like never named, posterior normalised."""
        self.assertNotIn("tuning_like", d["verdict"]["named"])
        self.assertAlmostEqual(sum(d["which"]["posterior"].values()), 1.0, places=12)
        json.dumps(d, allow_nan=False)  # plain JSON, no NaN / inf


class ClosedForm(unittest.TestCase):
    """3 observables, 1 parameter, 1 effect; whitened r = (3, 0.7, -0.4), J_w = e1,
    S_w = (1, 1, 0) (sigma = 1, 2, 1; raw S = (1, 2, 0), raw residual = (3, 1.4, -0.4))."""

    def problem(self, prior_sd):
        return ga.GapProblem(
            keys=[{"test": t, "node": n, "feature": "peak"}
                  for t, n in (("impact", 2), ("bending", 4), ("compression", 6))],
            y_meas=[3.0, 1.4, -0.4], sigma=[1.0, 2.0, 1.0], y0=[0.0, 0.0, 0.0],
            J=[[1.0], [0.0], [0.0]], S=[[1.0], [2.0], [0.0]], param_names=["t"],
            effect_names=["e"], param_prior_sd=prior_sd, effect_ranges=[2.0])

    def test_plain_projection(self):
        # (I - P_J) s_w = (0, 1, 0): phi = 0.7 / 1, SE = 1, Delta chi2 = 0.49, ident = 1/sqrt 2
        d = ga.diagnose(self.problem(None))
        e = effect_row(d, "e")
        self.assertAlmostEqual(e["phi_hat"], 0.7, places=12)
        self.assertAlmostEqual(e["se"], 1.0, places=12)
        self.assertAlmostEqual(e["identifiability"], 1.0 / math.sqrt(2.0), places=12)
        self.assertAlmostEqual(e["detectability"], 2.0, places=12)  # |s_perp| * range
        self.assertAlmostEqual(e["delta_chi2"], 0.49, places=12)
        self.assertAlmostEqual(e["delta_bic"], 0.49 - math.log(3.0), places=12)
        self.assertAlmostEqual(e["ci95"][1] - 0.7, 1.959963984540054, places=9)
        w = math.exp((0.49 - math.log(3.0)) / 2.0)
        self.assertAlmostEqual(d["which"]["posterior"]["e"], w / (1.0 + w), places=12)
        rc = d["recalibration"]  # theta absorbs row 1 exactly: chi2 = 0.7^2 + 0.4^2
        self.assertAlmostEqual(rc["dtheta"]["t"], 3.0, places=12)
        self.assertAlmostEqual(rc["chi2"], 0.65, places=12)
        self.assertAlmostEqual(rc["dof"], 2.0, places=12)
        self.assertAlmostEqual(d["where"]["chi2"], 9.0 + 0.49 + 0.16, places=12)

    def test_ridge_projection(self):
        # Prior SD 1 on t: minimise (3 - t - phi)^2 + (0.7 - phi)^2 + 0.16 + t^2.
        # d/dt = 0 -> t = (3 - phi)/2; d/dphi = 0 -> 1.5 phi = 2.2. Metric M = diag(1/2, 1, 1):
        # s'Ms = 1.5, s'Mr = 2.2, Delta chi2 = 2.2^2 / 1.5. The identifiability is the plain
        # projection's, 1/sqrt 2, whatever the prior: what any retuning could absorb.
        prob = self.problem([1.0])
        e = effect_row(ga.diagnose(prob), "e")
        self.assertAlmostEqual(e["phi_hat"], 2.2 / 1.5, places=12)
        self.assertAlmostEqual(e["se"], 1.0 / math.sqrt(1.5), places=12)
        self.assertAlmostEqual(e["identifiability"], 1.0 / math.sqrt(2.0), places=12)
        self.assertAlmostEqual(e["delta_chi2"], 2.2 ** 2 / 1.5, places=12)
        fit = ga.linear_fit(prob, ["e"])  # the joint fit agrees with the projection formulas
        self.assertAlmostEqual(fit["phi"][0], 2.2 / 1.5, places=12)
        self.assertAlmostEqual(fit["dtheta"][0], (3.0 - 2.2 / 1.5) / 2.0, places=12)
        rc = ga.diagnose(prob)["recalibration"]  # t = 3/2; hat trace 1/(1+1)
        self.assertAlmostEqual(rc["dtheta"]["t"], 1.5, places=12)
        self.assertAlmostEqual(rc["chi2"], 1.5 ** 2 + 0.65, places=12)
        self.assertAlmostEqual(rc["penalty"], 2.25, places=12)
        self.assertAlmostEqual(rc["dof"], 2.5, places=12)

    def test_retuned_norm(self):
        # dy = the raw residual (3, 1.4, -0.4), whitened (3, 0.7, -0.4). A flat prior absorbs
        # row 1: 0.7^2 + 0.4^2 left. Prior SD 1: min (3 - t)^2 + t^2 = 4.5 at t = 1.5.
        dy = [3.0, 1.4, -0.4]
        self.assertAlmostEqual(ga.retuned_norm(self.problem(None), dy), math.sqrt(0.65),
                               places=12)
        self.assertAlmostEqual(ga.retuned_norm(self.problem([1.0]), dy), math.sqrt(4.5 + 0.65),
                               places=12)


class Pieces(unittest.TestCase):
    def test_holm(self):
        # p = 6.3e-5 <= 0.05/3, 0.0124 <= 0.05/2, 0.92 > 0.05: Holm rejects two; plain
        # Bonferroni (0.0124 > 0.05/3) would reject only one.
        p = [0.92, 6.3e-5, 0.0124]
        self.assertEqual(list(ga.holm_bonferroni(p, 0.05)), [False, True, True])
        # 0.02 <= 0.05/2 then 0.04 <= 0.05/1; but 0.03 > 0.05/2 stops the procedure at once.
        self.assertEqual(list(ga.holm_bonferroni([0.04, 0.02], 0.05)), [True, True])
        self.assertEqual(list(ga.holm_bonferroni([0.04, 0.03], 0.05)), [False, False])

    def test_group_summaries_and_z(self):
        y = WORLD.observe(3, effects={"distinct_a": 1.0})
        d = ga.diagnose(WORLD.problem(y))
        z = (y - WORLD.y0) / WORLD.sigma
        got = [o["z"] for o in d["where"]["observables"]]
        np.testing.assert_allclose(got, z, rtol=1e-12)
        bending = np.array([k["test"] == "bending" for k in KEYS])
        g = d["where"]["groups"]["test"]["bending"]
        self.assertEqual(g["n"], 12)
        self.assertAlmostEqual(g["mean_abs_z"], np.mean(np.abs(z[bending])), places=12)
        self.assertAlmostEqual(g["rms_z"], np.sqrt(np.mean(z[bending] ** 2)), places=12)
        self.assertEqual(d["where"]["groups"]["node"]["none"]["n"], 4)
        self.assertAlmostEqual(d["where"]["chi2"], float(z @ z), places=9)

    def test_apply_fit_and_refine_step(self):
        y = WORLD.observe(5, tune=0.5, effects={"distinct_b": WORLD.phi_for("distinct_b", 8)})
        prob = WORLD.problem(y)
        fit = ga.linear_fit(prob, ["distinct_b"])
        # Linear world: one frozen-Jacobian step from an arbitrary point lands on the fit.
        start_t, start_p = np.full(4, 0.3), np.array([0.0, 0.0, 0.0, 0.5, 0.0])
        y_start = ga.apply_fit(WORLD.y0, WORLD.J, WORLD.S, start_t, start_p)
        step = ga.refine_step(prob, y_start, start_t, start_p, ["distinct_b"])
        np.testing.assert_allclose(step["dtheta"], fit["dtheta"], atol=1e-10)
        np.testing.assert_allclose(step["phi"], fit["phi"], atol=1e-10)
        y_fit = ga.apply_fit(WORLD.y0, WORLD.J, WORLD.S, fit["dtheta"], fit["phi"])
        self.assertAlmostEqual(ga.chi2_of(prob, y_fit), fit["chi2"], places=9)
        self.assertAlmostEqual(fit["phi"][2], 0.0)  # effects not named stay at 0

    def test_nonnegative_effect_is_fitted_on_its_bound(self):
        # A world whose measurement lies on the negative side of distinct_b: the free fit puts
        # phi < 0; held at phi >= 0 the fit must be the tuning-only fit (the bound's optimum),
        # not the free fit's theta with phi cut to 0 afterwards (its chi2 is larger).
        y = WORLD.observe(5, tune=0.5, effects={"distinct_b": -WORLD.phi_for("distinct_b", 8)})
        prob = WORLD.problem(y)
        free = ga.linear_fit(prob, ["distinct_b"])
        self.assertLess(free["phi"][1], 0.0)
        held = ga.linear_fit(prob, ["distinct_b"], nonnegative=["distinct_b"])
        tuning = ga.linear_fit(prob, [])
        self.assertEqual(held["phi"][1], 0.0)
        np.testing.assert_allclose(held["dtheta"], tuning["dtheta"], atol=1e-12)
        cut = ga.apply_fit(WORLD.y0, WORLD.J, WORLD.S, free["dtheta"], np.zeros(len(EFFECTS)))
        self.assertLess(held["chi2"], ga.chi2_of(prob, cut))
        # On the positive side the bound is inactive and changes nothing.
        y = WORLD.observe(5, tune=0.5, effects={"distinct_b": WORLD.phi_for("distinct_b", 8)})
        prob = WORLD.problem(y)
        np.testing.assert_allclose(ga.linear_fit(prob, ["distinct_b"], ["distinct_b"])["phi"],
                                   ga.linear_fit(prob, ["distinct_b"])["phi"], atol=0)
        # refine_step passes the bound on (a linear world: it lands on the bounded fit).
        start_t, start_p = np.full(4, 0.3), np.array([0.0, 0.5, 0.0, 0.0, 0.0])
        y_start = ga.apply_fit(WORLD.y0, WORLD.J, WORLD.S, start_t, start_p)
        y = WORLD.observe(5, tune=0.5, effects={"distinct_b": -WORLD.phi_for("distinct_b", 8)})
        prob = WORLD.problem(y)
        step = ga.refine_step(prob, y_start, start_t, start_p, ["distinct_b"], ["distinct_b"])
        np.testing.assert_allclose(step["dtheta"], tuning["dtheta"], atol=1e-10)
        self.assertEqual(step["phi"][1], 0.0)

    def test_branches_follow_a_kinked_response_to_its_side(self):
        # distinct_a's response has a kink at the baseline: dy/dphi = s_a for phi > 0 and
        # -0.3 s_a + u (u a direction of its own) for phi < 0 (a fracture path that switches
        # on one side). The truth lies on the negative side, 10 noise SDs outside what tuning
        # absorbs (plain projection by numpy's QR, as in World.phi_for).
        pos, neg = WORLD.S.copy(), WORLD.S.copy()
        u = np.random.default_rng(11).normal(size=N)
        neg[:, 0] = -0.3 * WORLD.S[:, 0] + WORLD.sigma * u
        central = WORLD.S.copy()
        central[:, 0] = 0.5 * (pos[:, 0] + neg[:, 0])
        q, _ = np.linalg.qr(WORLD.jw)
        sw_neg = neg[:, 0] / WORLD.sigma
        phi = -10.0 / np.linalg.norm(sw_neg - q @ (q.T @ sw_neg))

        def problem(y):
            return dataclasses.replace(WORLD.problem(y), S=central)

        y = WORLD.observe(7, tune=0.5) + neg[:, 0] * phi
        chosen, labels = ga.choose_branches(problem(y), pos, neg, ["distinct_a", "twin_1"])
        # A one-sided effect (a scatter) never takes the phi < 0 branch.
        self.assertNotIn(ga.choose_branches(problem(y), pos, neg, ["distinct_a"],
                                            positive_only=["distinct_a"])[1]["distinct_a"],
                         ("-", "-1"))
        self.assertEqual(labels["distinct_a"], "-")
        np.testing.assert_array_equal(chosen.S[:, 0], neg[:, 0])
        np.testing.assert_array_equal(chosen.S[:, 2:], central[:, 2:])  # not branched: kept
        v = ga.diagnose(chosen)["verdict"]
        self.assertEqual(v["named"], ["distinct_a"], v["reason"])
        self.assertLessEqual(abs(v["magnitudes"]["distinct_a"] - phi),
                             3.0 * v["magnitude_se"]["distinct_a"])
        # The central difference averages in the other side: its magnitude is far off (or
        # another signature is named).
        vc = ga.diagnose(problem(y))["verdict"]
        self.assertTrue(vc["named"][:1] != ["distinct_a"] or abs(
            vc["magnitudes"]["distinct_a"] - phi) > 3.0 * vc["magnitude_se"]["distinct_a"])
        # Data along the negative branch's column but with phi > 0 lie on no point of that
        # branch: it is not chosen.
        y = WORLD.observe(7, tune=0.5) - neg[:, 0] * phi
        self.assertNotEqual(ga.choose_branches(problem(y), pos, neg, ["distinct_a"])[1]
                            ["distinct_a"], "-")

    def test_no_measured_rows_choose_no_branch_and_one_row_still_gets_a_verdict(self):
        # A cross-validation fold that holds out the only measured row leaves none to train
        # on (a user's table with one value): no evidence, no branch, no error.
        empty = WORLD.problem(np.full(N, np.nan))
        chosen, labels = ga.choose_branches(empty, WORLD.S, -WORLD.S, ["distinct_a"])
        self.assertEqual(labels, {"distinct_a": None})
        np.testing.assert_array_equal(chosen.S, WORLD.S)
        y = np.full(N, np.nan)
        y[0] = WORLD.y0[0] + 5.0 * WORLD.sigma[0]
        v = ga.diagnose(WORLD.problem(y))["verdict"]
        self.assertEqual(v["named"], [])  # one row cannot tell an effect from tuning

    def test_secant_update_reproduces_the_step_and_keeps_the_rest(self):
        prob = WORLD.problem(WORLD.y0)
        rng = np.random.default_rng(11)
        step_t, step_p = rng.normal(0.0, 0.2, len(PARAMS)), np.zeros(len(EFFECTS))
        step_p[1] = 0.7
        dy = rng.normal(size=N)  # any simulated change, not J dx
        dy[3] = np.nan
        up = ga.secant_update(prob, step_t, step_p, dy, ["distinct_b"])
        dx = np.concatenate([step_t, [step_p[1]]])
        A_new = np.hstack([up.J, up.S[:, [1]]])
        A_old = np.hstack([WORLD.J, WORLD.S[:, [1]]])
        rows = np.arange(N) != 3
        # The secant condition: the new slopes map the step onto the simulated change.
        np.testing.assert_allclose((A_new @ dx)[rows], dy[rows], atol=1e-10)
        np.testing.assert_allclose(A_new[3], A_old[3], rtol=0, atol=0)
        # Unchanged on a direction orthogonal to the step in the scaled norm (prior SD 1 for
        # the parameters, range 2 for the effect): v = (0.., 1 on theta_0) - c dx.
        scale = np.concatenate([np.ones(len(PARAMS)), [2.0]])
        e0 = np.zeros(len(dx))
        e0[0] = 1.0
        v = e0 - dx * (np.dot(e0 / scale, dx / scale) / np.dot(dx / scale, dx / scale))
        np.testing.assert_allclose(A_new @ v, A_old @ v, atol=1e-10)
        # Effects not named keep their columns; a zero step changes nothing.
        np.testing.assert_array_equal(up.S[:, [0, 2, 3, 4]], WORLD.S[:, [0, 2, 3, 4]])
        same = ga.secant_update(prob, np.zeros(len(PARAMS)), np.zeros(len(EFFECTS)), dy)
        np.testing.assert_array_equal(same.J, WORLD.J)

    def test_no_degrees_of_freedom_left(self):
        # 4 observables, 6 free parameters: tuning fits exactly (dof 0), which is no evidence
        # of a gap, so an 8-sigma baseline miss is "parameter tuning explains it".
        rng = np.random.default_rng(8)
        prob = ga.GapProblem(keys=KEYS[:4], y_meas=np.full(4, 8.0), sigma=np.ones(4),
                             y0=np.zeros(4), J=rng.normal(size=(4, 6)), S=rng.normal(size=(4, 1)),
                             param_names=list("abcdef"), effect_names=["e"])
        d = ga.diagnose(prob)
        self.assertLess(d["where"]["p_value"], 1e-10)
        self.assertLess(d["recalibration"]["chi2"], 1e-20)
        self.assertEqual(d["recalibration"]["p_value"], 1.0)
        self.assertIsNone(d["recalibration"]["G"])
        self.assertEqual(d["verdict"]["status"], "parameter tuning explains it")

    def test_cross_validation_folds(self):
        d = ga.diagnose(WORLD.problem(WORLD.observe(1)))
        cv = d["how_far"]["cross_validation"]
        lono = cv["leave_one_node_out"]["folds"]
        self.assertEqual([f["held_out"] for f in lono], ["node 2", "node 4", "node 6", "node 8"])
        self.assertEqual(sum(f["n"] for f in lono), 36)  # crusher rows (no node) never held out
        self.assertEqual(sum(f["n"] for f in cv["leave_one_test_out"]["folds"]), 40)
        self.assertIsNone(d["how_far"]["heldout_shrinkage"])  # nothing named

    def test_heldout_fold_against_lstsq(self):
        # Plain (unregularised) world: hold out the impact test, fit theta + distinct_a by
        # ordinary least squares on the other rows, predict the impact rows.
        world = World(prior_sd=None)
        y = world.observe(11, tune=0.5, effects={"distinct_a": world.phi_for("distinct_a", 8)})
        d = ga.diagnose(world.problem(y))
        self.assertEqual(d["verdict"]["named"], ["distinct_a"])
        r = (y - world.y0) / world.sigma
        held = np.array([k["test"] == "impact" for k in KEYS])
        fold = d["how_far"]["cross_validation"]["leave_one_test_out"]["folds"][0]
        self.assertEqual(fold["held_out"], "test impact")
        for model, cols in (("tuning", world.jw),
                            ("effect", np.column_stack([world.jw, world.sw[:, 0]])),
                            ("alone", world.sw[:, :1])):  # the parameters as calibrated
            coef = np.linalg.lstsq(cols[~held], r[~held], rcond=None)[0]
            expected = np.sum((r[held] - cols[held] @ coef) ** 2) / held.sum()
            self.assertAlmostEqual(fold["G_" + model], expected, places=9)
        # In sample, the effect alone: one slope through the origin, dof n - 1.
        s0 = world.sw[:, 0]
        alone = np.sum((r - s0 * (s0 @ r) / (s0 @ s0)) ** 2) / (r.size - 1)
        self.assertAlmostEqual(d["how_far"]["in_sample"]["G_alone"], alone, places=9)
        # Pooled over both schemes' folds, and the shrinkages against the baseline.
        pooled = d["how_far"]["pooled_heldout"]
        folds = [f for cv in d["how_far"]["cross_validation"].values() for f in cv["folds"]]
        total = sum(f["n"] for f in folds)
        for model in ("baseline", "effect", "alone"):
            self.assertAlmostEqual(pooled["G_" + model],
                                   sum(f["G_" + model] * f["n"] for f in folds) / total)
        for model in ("effect", "alone"):
            self.assertAlmostEqual(pooled[model + "_vs_baseline"],
                                   1.0 - pooled["G_" + model] / pooled["G_baseline"])


class Scenarios(CommonChecks):
    def test_a_noise_only_is_no_gap(self):
        statuses = [ga.diagnose(WORLD.problem(WORLD.observe(s))) for s in range(50)]
        for d in statuses:
            self.check_common(d)
        no_gap = sum(d["verdict"]["status"] == "no significant gap" for d in statuses)
        named = sum(bool(d["verdict"]["named"]) for d in statuses)
        self.assertGreaterEqual(no_gap, 45, "false-alarm rate above 10 %")
        self.assertLessEqual(named, 2)

    def test_b_parameter_shift_is_tuning(self):
        # |dtheta| = 1.5 prior SDs in a random direction: >= 1.5 x 5.3 = 8 noise SDs, since
        # the smallest singular value of the whitened J is 5.3.
        directions = np.random.default_rng(99).normal(size=(50, len(PARAMS)))
        shifts = 1.5 * directions / np.linalg.norm(directions, axis=1)[:, None]
        ds = [ga.diagnose(WORLD.problem(WORLD.observe(1000 + s, tune=shifts[s])))
              for s in range(50)]
        for d in ds:
            self.check_common(d)
            self.assertLess(d["where"]["p_value"], 0.05)  # the shift itself is visible
        tuned = sum(d["verdict"]["status"] == "parameter tuning explains it" for d in ds)
        self.assertGreaterEqual(tuned, 45)  # the tuned residual is a chi2 test at 5 %
        self.assertEqual(sum(bool(d["verdict"]["named"]) for d in ds), 0)

    def test_c_distinct_effect_named_recovered_and_shrinks(self):
        for name in ("distinct_a", "distinct_b"):
            for seed in range(5):
                phi = WORLD.phi_for(name, 10.0)
                d = ga.diagnose(WORLD.problem(WORLD.observe(200 + seed, tune=0.5,
                                                            effects={name: phi})))
                self.check_common(d)
                v = d["verdict"]
                self.assertEqual(v["status"], "effect named", v["reason"])
                self.assertEqual(v["named"], [name])
                self.assertLessEqual(abs(v["magnitudes"][name] - phi),
                                     3.0 * v["magnitude_se"][name])
                self.assertGreater(d["how_far"]["heldout_shrinkage"], 0.5)
                ins = d["how_far"]["in_sample"]
                self.assertLess(ins["G_effect"], ins["G_tuning"])

    def test_c_detection_rate_at_5_sigma(self):
        hits, hits_unchecked, refused = 0, 0, []
        for seed in range(20):
            phi = WORLD.phi_for("distinct_a", 5.0)
            prob = WORLD.problem(WORLD.observe(300 + seed, tune=0.5, effects={"distinct_a": phi}))
            d = ga.diagnose(prob)
            self.check_common(d)
            hits += d["verdict"]["named"][:1] == ["distinct_a"]
            hits_unchecked += ga.diagnose(prob, specimen_bic=None)["verdict"]["named"][:1] == \
                ["distinct_a"]
            first = d["which"]["sparse_fit"]["steps"][0]
            if first["outcome"] == "one specimen":
                refused.append(first["reason"])
        self.assertGreaterEqual(hits_unchecked, 18)
        # 36 % of distinct_a's projected signature lies in the 4 crusher rows (10 % of the
        # rows): the leave-one-specimen-out check refuses the draws whose evidence sits there,
        # and only those.
        self.assertGreaterEqual(hits, 16)
        self.assertEqual(hits + len(refused), hits_unchecked)
        self.assertTrue(all("without the crusher specimen" in r for r in refused), refused)

    def test_c_a_refused_effect_leaves_the_next_candidate(self):
        # distinct_a 5 SD outside the span of J, and on top the one-specimen spike above at
        # 10 SD along distinct_b, which then has the larger Delta BIC. distinct_b is refused
        # for resting on that specimen, and the step goes on to name distinct_a.
        rows = np.array([k["test"] == "bending" and k["node"] == 6 for k in KEYS])
        y = WORLD.y0 + WORLD.S[:, 0] * WORLD.phi_for("distinct_a", 5.0)
        y[rows] += 10.0 * WORLD.sigma[rows] * np.sign(WORLD.S[rows, 1])
        d = ga.diagnose(WORLD.problem(y))
        self.check_common(d)
        first = d["which"]["sparse_fit"]["steps"][0]
        self.assertEqual(first["outcome"], "named")
        self.assertEqual(d["verdict"]["named"], ["distinct_a"])
        self.assertTrue(first["reason"].startswith("distinct_b: Delta BIC falls to"), first)
        self.assertGreater(first["delta_bic"]["distinct_b"], first["delta_bic"]["distinct_a"])

    def test_c_evidence_from_one_specimen_is_refused(self):
        # 8 SDs on each of the three rows of the node-6 bending specimen, signed along
        # distinct_b there, and nothing elsewhere (a fracture path that switched in one
        # specimen). distinct_b fits it (named when unchecked), but without that specimen its
        # Delta BIC is negative: "no candidate explains this".
        rows = np.array([k["test"] == "bending" and k["node"] == 6 for k in KEYS])
        y = WORLD.y0.copy()
        y[rows] += 8.0 * WORLD.sigma[rows] * np.sign(WORLD.S[rows, 1])
        self.assertEqual(ga.diagnose(WORLD.problem(y), specimen_bic=None)["verdict"]["named"],
                         ["distinct_b"])
        d = ga.diagnose(WORLD.problem(y))
        self.check_common(d)
        self.assertEqual(d["verdict"]["named"], [])
        self.assertEqual(d["verdict"]["status"], "no candidate explains this")
        self.assertIn("distinct_b: Delta BIC falls to", d["verdict"]["reason"])
        self.assertIn("without the bending specimen of node 6", d["verdict"]["reason"])
        self.assertRegex(d["verdict"]["reason"], r"\d+ % of its projected signature lies there")

    def test_c_main_specimen_share_is_the_projected_signature_split_by_specimen(self):
        # Independent of the module: whiten, project J out by least squares, split |s_perp|^2
        # over the specimens (test x node) and take the largest part.
        prob = WORLD.problem(WORLD.observe(7))
        d = ga.diagnose(prob)
        Jw, Sw = WORLD.J / WORLD.sigma[:, None], WORLD.S / WORLD.sigma[:, None]
        resid = Sw - Jw @ np.linalg.lstsq(Jw, Sw, rcond=None)[0]
        labels = [(k["test"], k["node"]) for k in KEYS]
        for j, row in enumerate(d["which"]["effects"]):
            parts = {}
            for i, lab in enumerate(labels):
                parts[lab] = parts.get(lab, 0.0) + resid[i, j] ** 2
            lab, part = max(parts.items(), key=lambda kv: kv[1])
            total = float(resid[:, j] @ resid[:, j])
            if total < 1e-20:
                continue  # the tuning-like effect: nothing left to split
            self.assertAlmostEqual(row["main_specimen_share"], part / total, places=7)
            node = "none" if lab[1] is None else lab[1]
            self.assertEqual(row["main_specimen"], f"{lab[0]} node {node}")

    def test_c_directed_evidence_beats_the_omnibus_test(self):
        # Noise-free reality 4 SDs along distinct_a's projected signature: chi2 = 16 on 40
        # observables (p ~ 0.999, the omnibus test sees nothing), but Delta chi2 = 16 gives
        # Delta BIC = 16 - ln 40 = 12.3 >= 6, so the effect is named, with phi exact.
        phi = WORLD.phi_for("distinct_a", 4.0)
        y = WORLD.y0 + WORLD.S[:, 0] * phi
        d = ga.diagnose(WORLD.problem(y))
        self.assertGreater(d["where"]["p_value"], 0.9)
        self.assertEqual(d["verdict"]["status"], "effect named")
        self.assertAlmostEqual(d["verdict"]["magnitudes"]["distinct_a"], phi, places=9)

    def test_d_tuning_like_effect_is_not_identifiable(self):
        y = WORLD.observe(400, effects={"tuning_like": 1.0})
        d = ga.diagnose(WORLD.problem(y))
        self.check_common(d)
        self.assertEqual(d["verdict"]["status"], "parameter tuning explains it")
        self.assertLess(effect_row(d, "tuning_like")["identifiability"], 0.3)
        self.assertFalse(effect_row(d, "tuning_like")["identifiable"])
        # A shift of |5 TUNE_COMBO| = 4.5 prior SDs: the ridge penalty makes the (flat-prior)
        # tuning_like effect fit far better than penalised tuning (Delta BIC > 6), yet the
        # identifiability gate keeps it unnamed.
        big = ga.diagnose(WORLD.problem(WORLD.observe(401, effects={"tuning_like": 5.0})))
        self.check_common(big)
        self.assertGreater(effect_row(big, "tuning_like")["delta_bic"], 6.0)
        self.assertEqual(big["verdict"]["status"], "parameter tuning explains it")
        # Without the prior (plain projection) the signature vanishes entirely.
        plain = ga.diagnose(World(prior_sd=None).problem(y))
        self.assertLess(effect_row(plain, "tuning_like")["identifiability"], 1e-6)
        self.assertEqual(plain["verdict"]["status"], "parameter tuning explains it")

    def test_e_collinear_twins_are_ambiguous(self):
        s3, s4 = WORLD.s_perp[:, 3], WORLD.s_perp[:, 4]
        self.assertGreater(abs(s3 @ s4) / np.linalg.norm(s3) / np.linalg.norm(s4), 0.95)
        for seed in range(10):
            phi = WORLD.phi_for("twin_1", 6.0)
            d = ga.diagnose(WORLD.problem(WORLD.observe(500 + seed, tune=0.5,
                                                        effects={"twin_1": phi})))
            self.check_common(d)
            self.assertGreater(d["which"]["abs_cos"][3][4], 0.95)
            v = d["verdict"]
            self.assertEqual(v["status"], "ambiguous", v["reason"])
            self.assertEqual(v["named"], [])
            self.assertIn("twin_1", v["reason"])
            self.assertIn("twin_2", v["reason"])
            self.assertIn({"a": "twin_1", "b": "twin_2",
                           "abs_cos": d["which"]["abs_cos"][3][4]},
                          d["which"]["confusable_pairs"])

    def test_f_orthogonal_spike_has_no_candidate(self):
        world = World(zero_row=SPIKE_ROW)
        for seed in range(5):
            d = ga.diagnose(world.problem(world.observe(600 + seed, tune=0.5, spike=8.0)))
            self.check_common(d)
            v = d["verdict"]
            self.assertEqual(v["status"], "no candidate explains this", v["reason"])
            self.assertEqual(v["named"], [])
            z = [abs(o["z"]) for o in d["where"]["observables"]]
            self.assertEqual(int(np.argmax(z)), SPIKE_ROW)  # "where" points at the spike
            self.assertTrue(d["where"]["observables"][SPIKE_ROW]["holm_significant"])
            self.assertFalse(d["recalibration"]["consistent"])

    def test_g_two_effects_both_named(self):
        for seed in range(5):
            phi = {"distinct_a": WORLD.phi_for("distinct_a", 10.0),
                   "distinct_b": -WORLD.phi_for("distinct_b", 10.0)}
            d = ga.diagnose(WORLD.problem(WORLD.observe(700 + seed, tune=0.5, effects=phi)))
            self.check_common(d)
            v = d["verdict"]
            self.assertEqual(v["status"], "effects named", v["reason"])
            self.assertEqual(set(v["named"]), set(phi))
            for name, true in phi.items():
                self.assertLessEqual(abs(v["magnitudes"][name] - true),
                                     3.0 * v["magnitude_se"][name])
            one = ga.diagnose(WORLD.problem(WORLD.observe(700 + seed, tune=0.5, effects=phi)),
                              max_effects=1)
            self.assertEqual(len(one["verdict"]["named"]), 1)

    def test_i_unmeasured_observables_are_dropped(self):
        y = WORLD.observe(800, tune=0.5, effects={"distinct_a": WORLD.phi_for("distinct_a", 8)})
        drop = np.array([(k["test"] == "bending" and k["feature"] == "k0") or
                         k["feature"] == "roughness" for k in KEYS])
        self.assertEqual(int(drop.sum()), 5)
        y_nan, sigma_nan = y.copy(), WORLD.sigma.copy()
        y_nan[drop] = np.nan
        sigma_nan[drop] = np.nan  # not measured: no standard error either
        full = WORLD.problem(y_nan)
        full.sigma = sigma_nan
        keep = ~drop
        sliced = ga.GapProblem(keys=[k for k, m in zip(KEYS, keep) if m], y_meas=y[keep],
                               sigma=WORLD.sigma[keep], y0=WORLD.y0[keep], J=WORLD.J[keep],
                               S=WORLD.S[keep], param_names=PARAMS, effect_names=EFFECTS,
                               param_prior_sd=WORLD.prior_sd,
                               effect_ranges=np.full(len(EFFECTS), 2.0))
        d_full, d_sliced = ga.diagnose(full), ga.diagnose(sliced)
        self.assertEqual(d_full["where"]["n_obs"], 35)
        self.assertEqual(d_full["where"]["dropped"], [k for k, m in zip(KEYS, drop) if m])
        self.assertEqual(d_sliced["where"]["dropped"], [])
        d_full["where"].pop("dropped")
        d_sliced["where"].pop("dropped")
        self.assertEqual(d_full, d_sliced)
        self.assertEqual(d_full["verdict"]["named"], ["distinct_a"])


class MagnitudeUncertainty(unittest.TestCase):
    def test_birge_factor_by_hand(self):
        self.assertAlmostEqual(ga.birge_factor(36.0, 4.0), 3.0)
        self.assertEqual(ga.birge_factor(2.0, 4.0), 1.0)  # a fit within the noise: as is
        self.assertEqual(ga.birge_factor(5.0, 0.0), 1.0)  # no dof: nothing to judge by

    def test_scaled_intervals_hold_the_truth_when_the_noise_is_understated(self):
        """Data whose noise is 3 x the stated sigma: the plain 95 % intervals hold the truth
        about half the time (|N(0, 9)| <= 1.96), those x S near 95 %."""
        name, held = "distinct_a", {"plain": 0, "scaled": 0}
        seeds = range(40)
        for seed in seeds:
            rng = np.random.default_rng(5000 + seed)
            phi = WORLD.phi_for(name, 25.0)
            y = WORLD.y0 + 3.0 * WORLD.sigma * rng.normal(size=N) \
                + WORLD.S[:, EFFECTS.index(name)] * phi
            # One candidate: with the noise understated, spurious second effects get named.
            prob = dataclasses.replace(WORLD.problem(y), S=WORLD.S[:, :1], effect_names=[name],
                                       effect_ranges=np.array([2.0]))
            v = ga.diagnose(prob)["verdict"]
            self.assertEqual(v["named"], [name], v["reason"])
            fit = ga.linear_fit(prob, [name])
            self.assertAlmostEqual(v["se_scale_factor"], math.sqrt(fit["chi2"] / fit["dof"]))
            se, scaled = v["magnitude_se"][name], v["magnitude_se_scaled"][name]
            self.assertAlmostEqual(scaled, se * v["se_scale_factor"])
            lo, hi = v["magnitude_ci95_scaled"][name]
            self.assertAlmostEqual(hi - lo, 2.0 * ga.Z95 * scaled)
            err = abs(v["magnitudes"][name] - phi)
            held["plain"] += err <= ga.Z95 * se
            held["scaled"] += err <= ga.Z95 * scaled
        self.assertLess(held["plain"], 0.7 * len(seeds), held)
        self.assertGreater(held["scaled"], 0.85 * len(seeds), held)

    def test_interval_coverage_by_hand(self):
        cases = [
            # z plain 1.0 (held), scaled 0.5 (held)
            {"true_magnitude": {"a": 1.0}, "recovered_linear": {"a": 1.1},
             "recovered_linear_se": {"a": 0.1}, "recovered_linear_se_scaled": {"a": 0.2}},
            # z plain -4 (not held), scaled -1 (held); b was not named: left out
            {"true_magnitude": {"a": 1.0, "b": 2.0}, "recovered_linear": {"a": 0.6},
             "recovered_linear_se": {"a": 0.1}, "recovered_linear_se_scaled": {"a": 0.4}},
            {"true_magnitude": {}, "recovered_linear": {"a": 0.3},
             "recovered_linear_se": {"a": 0.1}, "recovered_linear_se_scaled": {"a": 0.1}},
        ]
        cov = ga.interval_coverage(cases)
        self.assertEqual((cov["n"], cov["held_plain"], cov["held_scaled"]), (2, 1, 2))
        self.assertAlmostEqual(cov["rms_z_plain"], math.sqrt((1.0 + 16.0) / 2))
        self.assertAlmostEqual(cov["rms_z_scaled"], math.sqrt((0.25 + 1.0) / 2))
        self.assertEqual(ga.interval_coverage([])["n"], 0)


class NonnegativeEffects(unittest.TestCase):
    """A scatter cannot be negative: with the effect marked, a residual along minus its
    signature gives it Delta chi2 = 0 (the optimum over phi >= 0 is phi = 0), so the naming
    passes it by; unmarked, the same data name it at phi < 0."""

    def test_a_negative_scatter_is_not_named(self):
        phi = -WORLD.phi_for("distinct_a", 10.0)
        y = WORLD.observe(7100, effects={"distinct_a": phi})
        free = ga.diagnose(WORLD.problem(y))["verdict"]
        self.assertEqual(free["named"], ["distinct_a"], free["reason"])
        self.assertLess(free["magnitudes"]["distinct_a"], 0.0)
        prob = dataclasses.replace(WORLD.problem(y), nonnegative_effects=["distinct_a"])
        d = ga.diagnose(prob)
        self.assertNotIn("distinct_a", d["verdict"]["named"])
        row = effect_row(d, "distinct_a")
        self.assertEqual(row["phi_hat"], 0.0)
        self.assertEqual(row["delta_bic"], -math.log(N))

    def test_a_positive_scatter_is_named_as_before(self):
        phi = WORLD.phi_for("distinct_a", 10.0)
        y = WORLD.observe(7101, effects={"distinct_a": phi})
        free = ga.diagnose(WORLD.problem(y))
        bound = ga.diagnose(dataclasses.replace(WORLD.problem(y),
                                                nonnegative_effects=["distinct_a"]))
        self.assertEqual(bound["verdict"]["named"], ["distinct_a"])
        self.assertEqual(json.dumps(bound["verdict"], sort_keys=True),
                         json.dumps(free["verdict"], sort_keys=True))

    def test_an_unknown_name_is_refused(self):
        with self.assertRaisesRegex(ValueError, "nonnegative_effects: nope not among"):
            dataclasses.replace(WORLD.problem(WORLD.y0), nonnegative_effects=["nope"])


class PreferredRefit(unittest.TestCase):
    """BIC between the retuned refit (9 parameters + 1 effect) and the effect alone (1) on
    50 rows: the retuning pays for itself only if it lowers chi2 by 9 ln 50 = 35.2."""

    def test_a_small_gain_does_not_pay_for_the_retuning(self):
        # chi2 100 against 125: 25 < 35.2, so the effect alone, though its G is higher
        got = ga.preferred_refit(50, 2.0, 2.5, 9)
        self.assertEqual(got["refit"], "alone")
        self.assertAlmostEqual(got["delta_bic"], 100.0 + 10 * math.log(50) - 125.0
                               - math.log(50))

    def test_a_large_gain_does(self):
        got = ga.preferred_refit(50, 1.0, 2.5, 9)
        self.assertEqual(got["refit"], "joint")
        self.assertAlmostEqual(got["delta_bic"], 50.0 - 125.0 + 9 * math.log(50))

    def test_a_tie_goes_to_the_smaller_model_and_no_rows_are_refused(self):
        # one row: ln 1 = 0, so equal G is an exact tie
        self.assertEqual(ga.preferred_refit(1, 2.0, 2.0, 9)["refit"], "alone")
        with self.assertRaises(ValueError):
            ga.preferred_refit(0, 1.0, 1.0, 9)


class Confusion(unittest.TestCase):
    CASES = [
        {"true": ["a"], "named": ["a"], "true_magnitude": {"a": 1.0}, "recovered": {"a": 1.1},
         "heldout_shrinkage": 0.8},
        {"true": ["a"], "named": ["b"], "true_magnitude": {"a": 1.0}, "recovered": {"b": 0.5},
         "heldout_shrinkage": 0.4},
        {"true": ["b"], "named": [], "status": "ambiguous", "true_magnitude": {"b": 2.0},
         "recovered": {}},
        {"true": [], "named": [], "status": "no significant gap"},
        {"true": [], "named": ["a"], "recovered": {"a": 0.3}},
        {"true": ["a", "b"], "named": ["b", "a"], "true_magnitude": {"a": 1.0, "b": 2.0},
         "recovered": {"a": 0.7, "b": 2.2}, "heldout_shrinkage": 0.6},
        {"true": ["a"], "named": ["a", "b"], "true_magnitude": {"a": 1.0},
         "recovered": {"a": 0.9, "b": 0.1}, "heldout_shrinkage": 0.9},
    ]

    def test_h_counts_by_hand(self):
        cm = ga.confusion_matrix(self.CASES, effect_names=["a", "b"])
        self.assertEqual(cm["rows"], ["a", "b", "a+b", "none"])
        self.assertEqual(cm["columns"], ["a", "b", "none", "ambiguous/none-named"])
        self.assertEqual(cm["counts"], [[2, 1, 0, 0], [0, 0, 0, 1], [0, 1, 0, 0], [1, 0, 1, 0]])
        self.assertEqual(cm["n_cases"], 7)
        # right first: case 1 yes, 2 no, 3 no, 4 yes (nothing named), 5 no, 6 yes (b in a+b),
        # 7 yes (a first; the extra b only spoils "all named correct")
        self.assertAlmostEqual(cm["accuracy_first"], 4 / 7)
        self.assertAlmostEqual(cm["accuracy_first_with_effect"], 3 / 5)
        self.assertAlmostEqual(cm["all_named_correct"], 3 / 7)
        # ratios a: 1.1, missing, 0.7, 0.9; b: missing, 1.1 -> within 25 %: 3 of 6
        ra, rb = cm["magnitude_ratios"]["a"], cm["magnitude_ratios"]["b"]
        self.assertAlmostEqual(ra[0], 1.1)
        self.assertIsNone(ra[1])
        self.assertAlmostEqual(ra[2], 0.7)
        self.assertAlmostEqual(ra[3], 0.9)
        self.assertIsNone(rb[0])
        self.assertAlmostEqual(rb[1], 1.1)
        self.assertAlmostEqual(cm["magnitude_within_25pct"], 3 / 6)
        self.assertAlmostEqual(cm["heldout_shrinkage_mean"], (0.8 + 0.4 + 0.6 + 0.9) / 4)
        self.assertAlmostEqual(cm["heldout_shrinkage_median"], (0.6 + 0.8) / 2)


class Report(unittest.TestCase):
    def test_j_write_report_and_json_round_trip(self):
        y = WORLD.observe(900, tune=0.5, effects={"distinct_a": WORLD.phi_for("distinct_a", 8)})
        y[3] = np.nan  # a hole in the heatmap
        d = ga.diagnose(WORLD.problem(y))
        with tempfile.TemporaryDirectory() as tmp:
            paths = ga.write_report(d, tmp, "Synthetic twin", extra_md="## Notes\n\nhello")
            for name in ("gap.json", "gap_report.md", "z_heatmap.png", "effect_match.png"):
                self.assertGreater(os.path.getsize(os.path.join(tmp, name)), 100, name)
            for key in ("z_heatmap", "effect_match"):
                with open(paths[key], "rb") as f:
                    self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
            with open(os.path.join(tmp, "gap.json")) as f:
                self.assertEqual(json.load(f), d)
            with open(os.path.join(tmp, "gap_report.md")) as f:
                md = f.read()
            for heading in ("# Synthetic twin", "## Where", "## Which", "## How far",
                            "## Verdict", "## Notes"):
                self.assertIn(heading + "\n", md)
            self.assertIn("**effect named**: distinct_a", md)
            cm = ga.confusion_matrix(Confusion.CASES)
            ga.plot_confusion(cm, os.path.join(tmp, "confusion.png"))
            self.assertGreater(os.path.getsize(os.path.join(tmp, "confusion.png")), 100)


if __name__ == "__main__":
    unittest.main()
