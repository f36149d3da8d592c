#!/usr/bin/python3
"""Sim-to-real gap diagnosis: WHERE the model misses, WHICH candidate effect explains the miss
(or a refusal to name one), and HOW FAR the gap shrinks once that effect is added.

This is the statistics engine only. Another module runs the simulations and hands over plain
arrays (a ``GapProblem``); everything here is linear algebra on those arrays, so a diagnosis is
cheap, deterministic and testable on synthetic problems with known answers.

Method (the project's research notes on gap diagnosis, guides/gap_methods_and_stalk_mechanics.md
sections 0 and 5):
  * Whitening: every residual, Jacobian and signature row is divided by
    sigma_tot = sqrt(sigma^2 + sigma_sim^2), so all norms below are in units of noise SDs.
  * Where: z-scores, a chi-square test of the baseline, Holm-Bonferroni per observable
    (Holm 1979), summaries by test / node / feature.
  * Recalibration: ridge-regularised weighted least squares in the parameter steps theta
    (a Gaussian prior N(0, param_prior_sd^2) on each step; MAP estimate, Tikhonov/ridge).
  * Which: every effect signature s is "projected" through the profile metric of the
    recalibration, s_perp = M^(1/2) s with M = I - J (J'J + L)^+ J', L = diag(1/prior_sd^2).
    With an infinite prior SD this is exactly (I - P_J) s, the plain projection; with a finite
    one it is the ridge-consistent generalisation, so that phi_hat = s_perp.r_perp/|s_perp|^2,
    SE = 1/|s_perp| and Delta chi2 = (s_perp.r_perp)^2/|s_perp|^2 are exactly the values of the
    joint (theta, phi) MAP fit with a flat prior on phi. Delta chi2 here is the drop of the MAP
    objective chi2 + prior penalty (the "profiled chi2"). Model comparison by BIC
    (Schwarz 1978), strength of evidence by the Kass & Raftery (1995) scale.
  * Sparse fit: forward selection over effects, each step refitting theta and all chosen phi
    jointly (i.e. re-projecting with the chosen signatures added to the nuisance columns).
  * How far: G = chi2/dof before, after tuning and after tuning + effect(s), in sample and on
    held-out folds (leave one node out, leave one test out). The noise floor is G = 1.
  * Magnitude uncertainty: SE = 1/|s_perp| holds if the model fits to the noise. Where the fit
    leaves chi2/dof > 1 the misfit is not in the noise model, and the named magnitudes' SEs
    are also given scaled by S = sqrt(chi2/dof) (Birge 1932, Phys. Rev. 40, 207; the Particle
    Data Group's scale factor), S = 1 otherwise. The blind twins check both intervals'
    coverage (``interval_coverage``).

Verdict rules (``Rules``; the defaults are the values below):
  1. An effect is named when, at its forward-selection step, it has the largest Delta BIC among
     the identifiable effects (identifiability |s_perp|/|s| >= 0.3), Delta BIC >= 6 ("strong",
     Kass & Raftery 1995) and no effect confusable with it (|cos| of the projected signatures
     > 0.9) scores within 2 BIC units of it. A second effect is named when the next step passes
     the same rules given the first. Its Delta BIC must also stay >= 2 ("positive") with the
     rows of any one specimen (test x node) left out: a fracture path that switches in one
     specimen moves its energy, displacement and roughness together, which one signature can
     fit (the simulation noise is heavy-tailed; a real effect moves several specimens). An
     effect refused so is set aside and the step judged again without it. This directed
     evidence is enough on its own: an effect can
     be named even if the omnibus chi-square of the baseline is not significant (the omnibus
     test has little power for a gap that lies along one signature).
  2. Otherwise, if step 1 found a strong best effect with a confusable rival within 2 units:
     "ambiguous" ("cannot tell A from B"), nothing named.
  3. Otherwise, baseline chi-square p > alpha (0.05): "no significant gap".
  4. Otherwise, recalibrated chi-square p > alpha: "parameter tuning explains it".
  5. Otherwise: "no candidate explains this".

Inputs, outputs and helpers:
  * ``GapProblem`` (a dataclass; ``GapProblem(**dict)`` or a plain dict accepted everywhere).
  * ``diagnose(problem, rules=None, **overrides) -> dict`` (JSON-serialisable).
  * ``apply_fit``, ``linear_fit``, ``refine_step``, ``chi2_of``: the linear prediction and a
    frozen-Jacobian Gauss-Newton step for a driver that refines the fit with new simulations.
  * ``confusion_matrix(cases)``, ``interval_coverage(cases)``, ``write_report(...)``,
    ``plot_confusion(cm, path)``.
"""

import dataclasses
import json
import math
import os

import matplotlib

matplotlib.use("Agg")  # batch jobs have no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

import figures  # noqa: E402

#: Two-sided 95 % normal quantile, for magnitude intervals.
Z95 = float(stats.norm.ppf(0.975))
#: A projected signature shorter than this fraction of its raw length counts as zero: the
#: parameters absorb the effect completely and its magnitude is undefined.
ZERO_SIGNATURE = 1e-9
#: Degrees of freedom below this count as none (round-off of n - trace of the hat matrix).
DOF_EPS = 1e-6
#: Statuses that mean "the tool saw no gap that needs an effect" (confusion matrix column).
NO_GAP_STATUSES = ("no significant gap", "parameter tuning explains it")
#: Confusion-matrix labels for "nothing named".
NONE_LABEL = "none"
UNNAMED_LABEL = "ambiguous/none-named"
#: Name of the effect-free model in the posterior over models.
BASELINE_MODEL = "baseline + tuning"


@dataclasses.dataclass(frozen=True)
class Rules:
    """Thresholds of the verdict (see the module docstring for how they combine)."""

    alpha: float = 0.05  # significance level of the chi-square and Holm tests
    strong_bic: float = 6.0  # Kass & Raftery 1995: 2 ln B >= 6 is "strong" evidence
    min_identifiability: float = 0.3  # |s_perp|/|s| below this: parameters mimic the effect
    confusable_cos: float = 0.9  # |cos| of projected signatures above this: confusable
    tie_bic: float = 2.0  # Kass & Raftery 1995: 2 ln B < 2 is "not worth a bare mention"
    min_detectability: float = 2.0  # |s_perp| * range below this: invisible (reported only)
    max_effects: int = 2  # largest number of effects the sparse fit may name
    #: Delta BIC an effect must keep with any one specimen's rows left out (Kass & Raftery
    #: 1995: 2-6 is "positive" evidence); None switches the check off.
    specimen_bic: float = 2.0


@dataclasses.dataclass
class GapProblem:
    """Measured observables, the baseline prediction and its linearisation.

    keys: n dicts {"test", "node" (int or None), "feature"}; y_meas (n,): measured means, NaN
    where not measured; sigma (n,): standard errors of y_meas; y0 (n,): baseline prediction;
    J (n, p): dy/dtheta per unit parameter step; S (n, k): dy/dphi per unit effect magnitude;
    param_prior_sd (p,): prior SD of each step (None or inf: unregularised); effect_ranges (k,):
    largest plausible |phi| (None: unknown, detectability not reported); sigma_sim (n,):
    simulation noise SD, added in quadrature (None: 0); nonnegative_effects: names of the
    effects that cannot be negative (a scatter): the naming scores them at phi >= 0.
    """

    keys: list
    y_meas: np.ndarray
    sigma: np.ndarray
    y0: np.ndarray
    J: np.ndarray
    S: np.ndarray
    param_names: list
    effect_names: list
    param_prior_sd: np.ndarray = None
    effect_ranges: np.ndarray = None
    sigma_sim: np.ndarray = None
    nonnegative_effects: list = None

    def __post_init__(self):
        n = len(self.keys)
        self.keys = [dict(k) for k in self.keys]
        self.y_meas = _vector(self.y_meas, n, "y_meas")
        self.sigma = _vector(self.sigma, n, "sigma")
        self.y0 = _vector(self.y0, n, "y0")
        self.J = _matrix(self.J, n, len(self.param_names), "J")
        self.S = _matrix(self.S, n, len(self.effect_names), "S")
        self.param_names = [str(x) for x in self.param_names]
        self.effect_names = [str(x) for x in self.effect_names]
        p, k = len(self.param_names), len(self.effect_names)
        self.param_prior_sd = _vector(self.param_prior_sd, p, "param_prior_sd", math.inf)
        self.effect_ranges = _vector(self.effect_ranges, k, "effect_ranges", math.nan)
        self.sigma_sim = _vector(self.sigma_sim, n, "sigma_sim", 0.0)
        self.nonnegative_effects = [str(x) for x in self.nonnegative_effects or []]
        unknown = sorted(set(self.nonnegative_effects) - set(self.effect_names))
        if unknown:
            raise ValueError(f"nonnegative_effects: {', '.join(unknown)} not among the effects "
                             f"({', '.join(self.effect_names)})")
        if not np.all(self.param_prior_sd > 0.0):
            raise ValueError("param_prior_sd must be > 0 (inf for an unregularised parameter)")
        for name in ("y0", "J", "S", "sigma_sim"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} must be finite (only y_meas may be NaN)")
        tot = self.sigma_tot[self.measured_mask()]
        if not np.all(tot > 0.0):
            raise ValueError("sigma_tot must be > 0 for every measured observable")

    @property
    def sigma_tot(self):
        """Total noise SD: measurement standard error and simulation noise in quadrature."""
        return np.sqrt(self.sigma ** 2 + self.sigma_sim ** 2)

    def nonnegative_mask(self):
        """(k,) True for each effect held at phi >= 0."""
        return np.array([n in self.nonnegative_effects for n in self.effect_names], dtype=bool)

    def measured_mask(self):
        """Rows with a measured value and a usable noise SD (the others are dropped)."""
        return np.isfinite(self.y_meas) & np.isfinite(self.sigma_tot)

    def subset(self, mask):
        """The problem restricted to the rows where ``mask`` is true."""
        mask = np.asarray(mask, dtype=bool)
        return dataclasses.replace(
            self, keys=[k for k, m in zip(self.keys, mask) if m], y_meas=self.y_meas[mask],
            sigma=self.sigma[mask], y0=self.y0[mask], J=self.J[mask], S=self.S[mask],
            sigma_sim=self.sigma_sim[mask])

    def whitened(self):
        """(r, Jw, Sw): residual, Jacobian and signatures in units of sigma_tot."""
        w = 1.0 / self.sigma_tot
        return (self.y_meas - self.y0) * w, self.J * w[:, None], self.S * w[:, None]


def _vector(x, n, name, default=None):
    if x is None:
        if default is None:
            raise ValueError(f"{name} is required")
        return np.full(n, default, dtype=float)
    v = np.asarray(x, dtype=float).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"{name}: expected {n} values, got {v.shape[0]}")
    return v


def _matrix(x, n, m, name):
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        a = a.reshape(n, m)
    if a.shape != (n, m):
        raise ValueError(f"{name}: expected shape ({n}, {m}), got {a.shape}")
    return a


def _as_problem(problem):
    return problem if isinstance(problem, GapProblem) else GapProblem(**problem)


# --------------------------------------------------------------------------------------------
# Linear algebra: ridge fits and the profile metric


def _stacked_svd(X, lam_sqrt):
    """Thin SVD of [X; diag(lam_sqrt)], negligible singular values dropped.

    Minimising |r - X b|^2 + |lam_sqrt * b|^2 is ordinary least squares on this stacked system
    (Tikhonov 1963 / ridge); the SVD avoids squaring the condition number in normal equations.
    Returns the top (data) block of U, the singular values and V'.
    """
    n = X.shape[0]
    a = np.vstack([X, np.diag(lam_sqrt)])
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    keep = s > s[0] * max(a.shape) * np.finfo(float).eps if s.size else s > 0
    return u[:n, keep], s[keep], vt[keep]


def ridge_fit(r, X, lam_sqrt):
    """MAP fit of r ~ X b with prior precision lam_sqrt^2 (0: flat) on each coefficient.

    Returns coef, its posterior covariance (X'X + L)^+, the data chi2, the prior penalty and
    the hat-matrix trace, the effective number of fitted parameters (Hastie, Tibshirani &
    Friedman 2009, eq. 3.50), so that dof = n - hat_trace.
    """
    r = np.asarray(r, dtype=float)
    m = X.shape[1]
    if m == 0:
        return {"coef": np.zeros(0), "cov": np.zeros((0, 0)), "chi2": float(r @ r),
                "penalty": 0.0, "hat_trace": 0.0}
    u_top, s, vt = _stacked_svd(X, lam_sqrt)
    coef = vt.T @ ((u_top.T @ r) / s)
    resid = r - X @ coef
    return {"coef": coef, "cov": (vt.T / s ** 2) @ vt, "chi2": float(resid @ resid),
            "penalty": float(np.sum((lam_sqrt * coef) ** 2)),
            "hat_trace": float(np.sum(u_top ** 2))}


def profile_root(X, lam_sqrt):
    """M^(1/2) for the profile metric M = I - X (X'X + L)^+ X' of the nuisance columns X.

    r'Mr is the minimum of the ridge objective over the nuisance coefficients, so projecting
    residual and signatures by M^(1/2) turns "refit the nuisance jointly" into plain dot
    products. With X = U_top S V' from the stacked SVD, M = I - U_top U_top'; writing
    U_top = P diag(c) Q' gives M^(1/2) = I - P diag(1 - sqrt(1 - c^2)) P'. With a flat prior
    (c = 1) this is the orthogonal projector I - P_X.
    """
    n = X.shape[0]
    if X.shape[1] == 0:
        return np.eye(n)
    u_top, _, _ = _stacked_svd(X, lam_sqrt)
    p, c, _ = np.linalg.svd(u_top, full_matrices=False)
    c = np.clip(c, 0.0, 1.0)
    return np.eye(n) - (p * (1.0 - np.sqrt(1.0 - c ** 2))) @ p.T


def _design(Jw, Sw, prior_sd, chosen):
    """Columns [J, S_chosen] and their square-root prior precisions (effects: flat prior)."""
    chosen = list(chosen)
    X = np.hstack([Jw, Sw[:, chosen]])
    lam_sqrt = np.concatenate([1.0 / prior_sd, np.zeros(len(chosen))])
    return X, lam_sqrt


def holm_bonferroni(p_values, alpha=0.05):
    """Booleans: which hypotheses Holm's (1979) step-down procedure rejects at level alpha."""
    p = np.asarray(p_values, dtype=float)
    m = p.size
    reject = np.zeros(m, dtype=bool)
    for rank, i in enumerate(np.argsort(p, kind="stable")):
        if p[i] > alpha / (m - rank):
            break
        reject[i] = True
    return reject


def _chi2_p(chi2, dof):
    """Upper-tail chi-square probability of a fit's residual.

    With no degrees of freedom left (n <= number of fitted parameters; dof is a float from a
    hat-matrix trace, so "none" means below DOF_EPS) the fit is exact and there is nothing
    to test: p = 1, a perfect fit being no evidence of a gap.
    """
    return float(stats.chi2.sf(chi2, dof)) if dof > DOF_EPS else 1.0


def _gap(chi2, dof):
    """G = chi2/dof, the gap measure with noise floor 1; None (NaN) without dof."""
    return chi2 / dof if dof > DOF_EPS else math.nan


# --------------------------------------------------------------------------------------------
# Where


def _node_label(node):
    return NONE_LABEL if node is None else str(node)


def _group_summaries(keys, z):
    """Mean |z|, rms z and max |z| of the observables grouped by test, by node, by feature."""
    out = {}
    for field in ("test", "node", "feature"):
        labels = [str(k.get(field)) if field != "node" else _node_label(k.get("node"))
                  for k in keys]
        groups = {}
        for label in dict.fromkeys(labels):
            zz = z[[lab == label for lab in labels]]
            groups[label] = {"n": int(zz.size), "mean_abs_z": float(np.mean(np.abs(zz))),
                             "rms_z": float(np.sqrt(np.mean(zz ** 2))),
                             "max_abs_z": float(np.max(np.abs(zz)))}
        out[field] = groups
    return out


def _where(prob, r, alpha):
    """z-scores per observable, the baseline chi-square test and per-observable significance."""
    n = r.size
    chi2 = float(r @ r)
    p_obs = 2.0 * stats.norm.sf(np.abs(r))  # two-sided normal tail per observable
    holm = holm_bonferroni(p_obs, alpha)
    observables = [{"key": key, "y_meas": ym, "y0": y0, "sigma_tot": st, "z": z, "p_value": p,
                    "holm_significant": bool(h), "above_2sigma": bool(abs(z) > 2.0)}
                   for key, ym, y0, st, z, p, h in zip(prob.keys, prob.y_meas, prob.y0,
                                                        prob.sigma_tot, r, p_obs, holm)]
    p_value = _chi2_p(chi2, n)
    return {"n_obs": n, "chi2": chi2, "dof": n, "G": chi2 / n, "p_value": p_value,
            "significant": bool(p_value < alpha), "n_holm_significant": int(holm.sum()),
            "n_above_2sigma": int(np.sum(np.abs(r) > 2.0)), "observables": observables,
            "groups": _group_summaries(prob.keys, r)}


# --------------------------------------------------------------------------------------------
# Recalibration


def _recalibration(r, Jw, prob, alpha):
    """Ridge recalibration of theta alone and the chi-square test of what it leaves."""
    fit = ridge_fit(r, Jw, 1.0 / prob.param_prior_sd)
    dof = r.size - fit["hat_trace"]
    p_value = _chi2_p(fit["chi2"], dof)
    se = np.sqrt(np.diag(fit["cov"]))
    return {"dtheta": dict(zip(prob.param_names, fit["coef"])),
            "dtheta_se": dict(zip(prob.param_names, se)), "chi2": fit["chi2"],
            "penalty": fit["penalty"], "objective": fit["chi2"] + fit["penalty"], "dof": dof,
            "G": _gap(fit["chi2"], dof), "p_value": p_value,
            "consistent": bool(p_value > alpha)}


# --------------------------------------------------------------------------------------------
# Which: per-effect scores, forward selection, the verdict


def _effect_scores(root, r, Sw, ranges, plain_root=None, nonnegative=None):
    """Projected-signature statistics of every effect for one nuisance metric ``root``.

    The identifiability uses ``plain_root`` (the flat-prior projector I - P_X) when given: what
    ANY retuning of the parameters could absorb, however far, not only what the prior allows;
    otherwise a pure tuning direction keeps a residue of about 1 / (sigma_min(J) prior_sd).
    An effect marked in ``nonnegative`` (k,) whose free estimate is below 0 is scored at its
    bound: the objective is a convex quadratic in its phi with the nuisance profiled out, so
    the optimum over phi >= 0 is phi = 0, which explains nothing (Delta chi2 = 0)."""
    n = r.size
    r_perp = root @ r
    s_perp = root @ Sw
    norm = np.linalg.norm(Sw, axis=0)
    perp = np.linalg.norm(s_perp, axis=0)
    ok = perp > ZERO_SIGNATURE * np.maximum(norm, np.finfo(float).tiny)
    dot = s_perp.T @ r_perp
    safe = np.where(ok, perp, 1.0)
    phi = np.where(ok, dot / safe ** 2, math.nan)
    se = np.where(ok, 1.0 / safe, math.inf)
    dchi2 = np.where(ok, dot ** 2 / safe ** 2, 0.0)
    if nonnegative is not None:
        at_bound = np.asarray(nonnegative, dtype=bool) & ok & (phi < 0.0)
        phi, dchi2 = np.where(at_bound, 0.0, phi), np.where(at_bound, 0.0, dchi2)
    unit = s_perp / safe
    cos = np.where(np.outer(ok, ok), unit.T @ unit, math.nan)
    return {"norm": norm, "perp": perp, "ok": ok,
            "plain_perp": s_perp if plain_root is None else plain_root @ Sw,
            "identifiability": (perp if plain_root is None
                                else np.linalg.norm(plain_root @ Sw, axis=0))
            / np.where(norm > 0.0, norm, math.inf),  # 0 for s = 0
            "detectability": perp * ranges, "phi": phi, "se": se, "delta_chi2": dchi2,
            # Schwarz 1978: one extra parameter costs ln n (no rows, as in a fold that holds
            # out every measured row: no evidence and no cost)
            "delta_bic": dchi2 - math.log(max(n, 1)),
            "cos": cos}


def _judge_step(sc, exclude, names, rules):
    """Apply the naming rules to one forward-selection step's scores."""
    k = len(names)
    eligible = [j for j in range(k) if j not in exclude and sc["ok"][j]
                and sc["identifiability"][j] >= rules.min_identifiability]
    if not eligible:
        return {"accepted": None, "best": None, "outcome": "none identifiable", "rivals": [],
                "reason": "no remaining candidate is identifiable "
                          f"(|s_perp|/|s| >= {rules.min_identifiability:g})"}
    best = max(eligible, key=lambda j: sc["delta_bic"][j])
    bic = sc["delta_bic"][best]
    out = {"accepted": None, "best": best, "rivals": []}
    if bic < rules.strong_bic:
        out.update(outcome="weak", reason=f"best identifiable candidate {names[best]} has "
                   f"Delta BIC = {bic:.2f} < {rules.strong_bic:g}")
        return out
    rivals = [j for j in range(k) if j != best and j not in exclude and sc["ok"][j]
              and abs(sc["cos"][best, j]) > rules.confusable_cos
              and sc["delta_bic"][j] >= bic - rules.tie_bic]
    if rivals:
        others = " or ".join(names[j] for j in rivals)
        detail = ", ".join(f"{names[j]}: |cos| = {abs(sc['cos'][best, j]):.3f}, Delta BIC = "
                           f"{sc['delta_bic'][j]:.2f}" for j in rivals)
        out.update(outcome="ambiguous", rivals=rivals,
                   reason=f"cannot tell {names[best]} from {others} ({names[best]}: Delta BIC = "
                   f"{bic:.2f}; {detail}; confusable above |cos| {rules.confusable_cos:g} and "
                   f"within {rules.tie_bic:g} BIC units)")
        return out
    out.update(accepted=best, outcome="named",
               reason=f"{names[best]}: Delta BIC = {bic:.2f} >= {rules.strong_bic:g} (strong), "
               f"identifiability {sc['identifiability'][best]:.2f}, no confusable rival")
    return out


def _specimens(keys):
    """Row masks of each specimen (test x node) among ``keys`` (one row each for Table 2's
    values, one per curve feature for the synthetic twins)."""
    labels = [(k["test"], k["node"]) for k in keys]
    return {lab: np.array([x == lab for x in labels]) for lab in dict.fromkeys(labels)}


def _share_of(plain_perp, rows):
    """Share of each column's squared length |(I - P_X) s|^2 (whitened) on ``rows``."""
    total = np.sum(plain_perp ** 2, axis=0)
    part = np.sum(plain_perp[rows] ** 2, axis=0)
    return np.where(total > 0.0, part / np.where(total > 0.0, total, 1.0), 0.0)


def _specimen_shares(plain_perp, keys):
    """Per effect: the specimen (test x node) that holds the largest share of its projected
    signature's squared length, and that share. A share near 1 means the tests see the
    effect through that one specimen only: the one-specimen rule cannot confirm it from the
    others, and a second specimen of that test and node (another packing or size) is the
    experiment that would."""
    best = [(0.0, None)] * plain_perp.shape[1]
    for lab, rows in _specimens(keys).items():
        for j, share in enumerate(_share_of(plain_perp, rows)):
            if share > best[j][0]:
                best[j] = (float(share), lab)
    return best


def _without_each_specimen(r, Jw, Sw, prob, chosen, best):
    """(lowest Delta BIC of effect ``best``, the specimen whose rows, left out, give it)."""
    worst = (math.inf, None)
    for lab, rows in _specimens(prob.keys).items():
        keep = ~rows
        X, lam = _design(Jw[keep], Sw[keep], prob.param_prior_sd, chosen)
        bic = _effect_scores(profile_root(X, lam), r[keep], Sw[keep], prob.effect_ranges,
                             nonnegative=prob.nonnegative_mask())["delta_bic"][best]
        if bic < worst[0]:
            worst = (float(bic), lab)
    return worst


def _check_one_specimen(decision, sc, r, Jw, Sw, prob, chosen, rules):
    """Rule 1's leave-one-specimen-out test on an accepted effect (the decision, updated)."""
    best = decision["accepted"]
    if best is None or rules.specimen_bic is None:
        return decision
    bic, lab = _without_each_specimen(r, Jw, Sw, prob, chosen, best)
    if lab is None or bic >= rules.specimen_bic:
        return decision
    name = prob.effect_names[best]
    share = float(_share_of(sc["plain_perp"][:, [best]], _specimens(prob.keys)[lab])[0])
    return {**decision, "accepted": None, "outcome": "one specimen",
            "reason": f"{name}: Delta BIC falls to {bic:.2f} < {rules.specimen_bic:g} without the "
                      f"{lab[0]} specimen of node {_node_label(lab[1])}: its evidence rests on "
                      "one specimen (a fracture path that switches there does as much; "
                      f"{100 * share:.0f} % of its projected signature lies there)"}


def _judge_with_specimen_check(sc, r, Jw, Sw, prob, chosen, rules):
    """_judge_step, then the one-specimen check on the effect it accepts; a refused effect is
    set aside and the step judged again without it (a real effect can switch the fracture path
    of one specimen, which another signature then fits best)."""
    refused, reasons = [], []
    while True:
        decision = _judge_step(sc, chosen + refused, prob.effect_names, rules)
        checked = _check_one_specimen(decision, sc, r, Jw, Sw, prob, chosen, rules)
        if checked is decision:
            break
        refused.append(decision["accepted"])
        reasons.append(checked["reason"])
    if not refused:
        return decision
    keep = decision["accepted"] is not None or decision["outcome"] == "ambiguous"
    return {**decision, "outcome": decision["outcome"] if keep else "one specimen",
            "best": refused[0] if decision["best"] is None else decision["best"],
            "reason": "; ".join(reasons + [decision["reason"]])}


def _forward_select(r, Jw, Sw, prob, rules):
    """Forward selection with BIC stopping: each step re-projects with the chosen effects
    added to the nuisance columns, i.e. refits theta and all chosen phi jointly."""
    chosen, steps = [], []
    names = prob.effect_names
    for _ in range(max(0, rules.max_effects)):
        X, lam = _design(Jw, Sw, prob.param_prior_sd, chosen)
        sc = _effect_scores(profile_root(X, lam), r, Sw, prob.effect_ranges,
                            plain_root=profile_root(X, np.zeros_like(lam)),
                            nonnegative=prob.nonnegative_mask())
        decision = _judge_with_specimen_check(sc, r, Jw, Sw, prob, chosen, rules)
        steps.append({"given": [names[j] for j in chosen], "scores": sc, **decision})
        if decision["accepted"] is None:
            break
        chosen.append(decision["accepted"])
    return chosen, steps


def _posterior(delta_bic, names):
    """Approximate posterior over {baseline + tuning, each single effect}, equal prior odds:
    p_k proportional to exp(Delta BIC_k / 2) (Schwarz 1978; Kass & Raftery 1995 eq. 9)."""
    logw = np.concatenate([[0.0], np.asarray(delta_bic, dtype=float) / 2.0])
    w = np.exp(logw - logw.max())
    w /= w.sum()
    return dict(zip([BASELINE_MODEL] + list(names), w))


def _effect_table(sc, names, ranges, rules, keys):
    """The per-effect rows of the 'which' section (unconditional scores: nuisance = theta)."""
    rows = []
    shares = _specimen_shares(sc["plain_perp"], keys)
    for j, name in enumerate(names):
        phi, se = sc["phi"][j], sc["se"][j]
        det = sc["detectability"][j]
        rows.append({
            "effect": name, "signature_norm": sc["norm"][j],
            "projected_norm": sc["perp"][j], "identifiability": sc["identifiability"][j],
            "identifiable": bool(sc["ok"][j]
                                 and sc["identifiability"][j] >= rules.min_identifiability),
            "detectability": det, "detectable": None if math.isnan(det)
            else bool(det >= rules.min_detectability),
            "phi_hat": phi, "se": se, "ci95": [phi - Z95 * se, phi + Z95 * se],
            "within_range": None if math.isnan(ranges[j]) or math.isnan(phi)
            else bool(abs(phi) <= ranges[j]),
            "delta_chi2": sc["delta_chi2"][j], "delta_bic": sc["delta_bic"][j],
            "main_specimen": None if shares[j][1] is None
            else f"{shares[j][1][0]} node {_node_label(shares[j][1][1])}",
            "main_specimen_share": shares[j][0]})
    return rows


def _confusable_pairs(cos, names, threshold):
    return [{"a": names[i], "b": names[j], "abs_cos": abs(cos[i, j])}
            for i in range(len(names)) for j in range(i + 1, len(names))
            if np.isfinite(cos[i, j]) and abs(cos[i, j]) > threshold]


def _step_summary(step, names):
    """A forward-selection step without its score arrays, for the report."""
    best = step["best"]
    sc = step["scores"]
    return {"given": step["given"], "best": None if best is None else names[best],
            "best_delta_bic": None if best is None else sc["delta_bic"][best],
            "outcome": step["outcome"], "rivals": [names[j] for j in step["rivals"]],
            "reason": step["reason"],
            "delta_bic": dict(zip(names, sc["delta_bic"]))}


def _which(r, Jw, Sw, prob, rules):
    """Per-effect identifiability, detectability, magnitude and evidence, plus the sparse fit."""
    names = prob.effect_names
    chosen, steps = _forward_select(r, Jw, Sw, prob, rules)
    sc = steps[0]["scores"] if steps else _effect_scores(
        profile_root(*_design(Jw, Sw, prob.param_prior_sd, [])), r, Sw, prob.effect_ranges,
        nonnegative=prob.nonnegative_mask())
    which = {"effects": _effect_table(sc, names, prob.effect_ranges, rules, prob.keys),
             "posterior": _posterior(sc["delta_bic"], names),
             "abs_cos": np.abs(sc["cos"]),
             "confusable_pairs": _confusable_pairs(sc["cos"], names, rules.confusable_cos),
             "sparse_fit": {"chosen": [names[j] for j in chosen],
                            "steps": [_step_summary(s, names) for s in steps]}}
    return which, chosen, steps


def birge_factor(chi2, dof):
    """S = sqrt(chi2/dof) when above 1, else 1 (Birge 1932; PDG scale factor): how much
    wider a fitted value's uncertainty is than its SE from the noise model, given the misfit
    the fit leaves. 1 without degrees of freedom (nothing to judge the misfit by)."""
    if dof <= DOF_EPS:
        return 1.0
    return math.sqrt(max(1.0, chi2 / dof))


def scatter_sd_at(chords, magnitude):
    """Relative SD between specimens that a scatter at `magnitude` makes by itself, per row:
    piecewise linear in the magnitude through (0, 0) and the chords [(c, rel_sd per row)] in
    increasing c, held at the last chord beyond it (a scatter's spread grows with its size,
    so holding it only weakens a refutation)."""
    cs = [0.0] + [float(c) for c, _ in chords]
    sds = [np.zeros_like(np.asarray(chords[0][1], dtype=float))] + \
        [np.asarray(sd, dtype=float) for _, sd in chords]
    if magnitude >= cs[-1]:
        return sds[-1]
    k = next(i for i in range(1, len(cs)) if magnitude <= cs[i])
    t = (magnitude - cs[k - 1]) / (cs[k] - cs[k - 1])
    return sds[k - 1] + t * (sds[k] - sds[k - 1])


def scatter_consistency(chords, realisations, means, replicate_sd, replicate_n, magnitude,
                        level=0.05, grid=np.linspace(0.0, 1.0, 201)):
    """Is a scatter at `magnitude` consistent with the measured replicate scatter? The
    scatter alone makes specimens differ by scatter_sd_at() x |mean| (estimated from
    `realisations` runs, K - 1 degrees of freedom); any other cause of scatter only adds to
    the measured variance s^2 (n - 1 degrees of freedom). So per row F = s^2 / sigma^2 is at
    least F(n - 1, K - 1)-distributed if the scatter is there, and p_i = P(F(n - 1, K - 1)
    <= F) is a valid (conservative) p-value; Fisher's -2 sum ln p_i, chi2 on 2 m degrees of
    freedom over the m rows the scatter acts on, combines them (Fisher 1932). Rows with
    fewer than two replicates or no predicted scatter are left out. Returns the combined p,
    refuted (p < level), the largest magnitude on `grid` with p >= level
    ('max_consistent'), the rows used with their p_i and measured and predicted relative SDs."""
    sd = np.asarray(replicate_sd, dtype=float)
    n = np.asarray(replicate_n, dtype=float)
    mu = np.abs(np.asarray(means, dtype=float))
    base = np.isfinite(sd) & (n >= 2) & np.isfinite(mu) & (mu > 0)

    def test(c):
        pred = scatter_sd_at(chords, c)
        use = base & (pred > 0)
        if not use.any():
            return use, np.array([]), 1.0, pred
        ratio = (sd[use] / mu[use]) ** 2 / pred[use] ** 2
        p_i = stats.f.cdf(ratio, n[use] - 1, realisations - 1)
        fisher = -2.0 * np.sum(np.log(np.maximum(p_i, 1e-300)))
        return use, p_i, float(stats.chi2.sf(fisher, 2 * int(use.sum()))), pred
    use, p_i, p, pred = test(magnitude)
    consistent = [float(c) for c in grid if test(c)[2] >= level]
    return {"magnitude": float(magnitude), "p": p, "refuted": p < level,
            "max_consistent": max(consistent) if consistent else 0.0,
            "rows": [int(i) for i in np.flatnonzero(use)], "row_p": [float(v) for v in p_i],
            "measured_relative_sd": list(sd[use] / mu[use]),
            "predicted_relative_sd": list(pred[use])}


def preferred_refit(n, g_joint, g_alone, n_params):
    """Which of the two full-simulation refits of the named effects the data prefer, by the
    Bayesian information criterion BIC = chi2 + k ln n (Schwarz 1978), chi2 = n G: with the
    parameters retuned or held at their calibration. Both fit the same n rows and the same
    effects, so the retuning must lower chi2 by n_params ln n to pay for its parameters (the
    effects' own terms cancel); a tie goes to the smaller model. Returns "refit" ("joint" or
    "alone") and delta_bic = BIC(joint) - BIC(alone) (> 0: the effect alone is preferred)."""
    if n < 1:
        raise ValueError(f"preferred_refit needs at least one measured row, got n = {n}")
    delta = n * (g_joint - g_alone) + n_params * math.log(n)
    return {"refit": "alone" if delta >= 0.0 else "joint", "delta_bic": float(delta)}


def _verdict(where, recal, steps, chosen, fit, names, rules):
    """Combine the tests in the order of the module docstring into one status."""
    first = steps[0] if steps else {"outcome": "weak", "reason": "no effects to test"}
    verdict = {"named": [names[j] for j in chosen], "magnitudes": {}, "magnitude_se": {},
               "magnitude_ci95": {}, "magnitude_se_scaled": {}, "magnitude_ci95_scaled": {},
               "se_scale_factor": birge_factor(fit["chi2"], fit["dof"]) if chosen else None}
    for j in chosen:
        phi, se = fit["phi"][j], fit["phi_se"][j]
        scaled = se * verdict["se_scale_factor"]
        verdict["magnitudes"][names[j]] = phi
        verdict["magnitude_se"][names[j]] = se
        verdict["magnitude_ci95"][names[j]] = [phi - Z95 * se, phi + Z95 * se]
        verdict["magnitude_se_scaled"][names[j]] = scaled
        verdict["magnitude_ci95_scaled"][names[j]] = [phi - Z95 * scaled, phi + Z95 * scaled]
    if chosen:
        status = "effect named" if len(chosen) == 1 else "effects named"
        reasons = [s["reason"] for s in steps if s["accepted"] is not None]
        if len(steps) > len(chosen) and steps[-1]["outcome"] == "ambiguous":
            reasons.append("a further effect: " + steps[-1]["reason"])
        if fit["dof"] > DOF_EPS:
            after = _chi2_p(fit["chi2"], fit["dof"])
            reasons.append(f"after the fit chi2/dof = {_gap(fit['chi2'], fit['dof']):.3g} (p = "
                           f"{after:.3g}{'' if after > rules.alpha else ': still significant'})")
        reason = "; ".join(reasons)
    elif first["outcome"] == "ambiguous":
        status, reason = "ambiguous", first["reason"]
    elif not where["significant"]:
        status = "no significant gap"
        reason = (f"baseline chi2/dof = {where['G']:.3g}, p = {where['p_value']:.3g} > "
                  f"{rules.alpha:g}")
    elif recal["consistent"]:
        status = "parameter tuning explains it"
        reason = (f"baseline p = {where['p_value']:.3g}; recalibrating theta gives chi2/dof = "
                  f"{recal['G']:.3g}, p = {recal['p_value']:.3g} > {rules.alpha:g}")
    else:
        status = "no candidate explains this"
        reason = (f"the recalibrated residual is significant (p = {recal['p_value']:.3g}) but "
                  f"no effect passes: {first['reason']}")
    verdict.update(status=status, reason=reason)
    return verdict


# --------------------------------------------------------------------------------------------
# How far: gap before / after, in sample and cross-validated


def _joint_fit(r, Jw, Sw, prior_sd, chosen):
    """Joint MAP fit of theta (ridge) and the chosen phi (flat), phi spread to all k effects."""
    X, lam = _design(Jw, Sw, prior_sd, chosen)
    fit = ridge_fit(r, X, lam)
    p, k = Jw.shape[1], Sw.shape[1]
    phi, phi_se = np.zeros(k), np.zeros(k)
    phi[chosen] = fit["coef"][p:]
    phi_se[chosen] = np.sqrt(np.diag(fit["cov"])[p:])
    return {"dtheta": fit["coef"][:p], "dtheta_se": np.sqrt(np.diag(fit["cov"])[:p]),
            "phi": phi, "phi_se": phi_se, "chi2": fit["chi2"], "penalty": fit["penalty"],
            "dof": r.size - fit["hat_trace"]}


def _heldout_chi2(r, X, lam, train):
    """chi2 on the rows outside ``train`` of a fit made on the rows inside it."""
    fit = ridge_fit(r[train], X[train], lam)
    resid = r[~train] - X[~train] @ fit["coef"]
    return float(resid @ resid)


def _fold_masks(keys, field):
    """label -> held-out mask, one fold per distinct value (rows without a node stay in)."""
    values = [k.get(field) for k in keys]
    labels = [v for v in dict.fromkeys(values) if v is not None]
    return {f"{field} {v}": np.array([x == v for x in values]) for v in labels}


def _cross_validate(r, designs, folds):
    """G on held-out rows for each model design; None when there are fewer than two folds.
    ``designs`` is {model: (X, lam)}, or a function of the held-out mask giving that (a fold
    whose effect columns are chosen on its training rows)."""
    if len(folds) < 2:
        return None
    rows = []
    for label, held in folds.items():
        row = {"held_out": label, "n": int(held.sum())}
        fold = designs(held) if callable(designs) else designs
        for model, (X, lam) in fold.items():
            row["G_" + model] = _heldout_chi2(r, X, lam, ~held) / row["n"]
        rows.append(row)
    return {"folds": rows, **_pool(rows, fold)}  # every fold has the same models


def _pool(rows, designs):
    """Pooled held-out G (total chi2 over total n); shrinkage 1 - G_effect/G_tuning, and
    against the baseline (the calibrated model as it is) for the effect with tuning and for
    the effect alone."""
    total = sum(row["n"] for row in rows)
    out = {"G_" + m: sum(row["G_" + m] * row["n"] for row in rows) / total for m in designs}
    out["shrinkage"] = (1.0 - out["G_effect"] / out["G_tuning"]
                        if "G_effect" in out and out["G_tuning"] > 0 else None)
    for model in ("effect", "alone"):
        if "G_" + model in out:
            out[model + "_vs_baseline"] = (1.0 - out["G_" + model] / out["G_baseline"]
                                           if out["G_baseline"] > 0 else None)
    return out


def _alone_design(Sw, chosen):
    """The chosen effects' columns with a flat prior and no parameter: the effects alone,
    the parameters as calibrated."""
    return Sw[:, list(chosen)], np.zeros(len(chosen))


def _how_far(r, Jw, Sw, prob, chosen, fold_Sw=None):
    """The gap G = chi2/dof before, after tuning, after tuning + the chosen effects, and
    after the chosen effects alone with the parameters as calibrated ("alone"). The joint
    fit frees the p parameters too, and on a fold's training rows they can bend towards
    what the held-out rows do not show; "alone" tells whether the effect itself predicts.
    ``fold_Sw(held)``, if given, is Sw with the effects' columns chosen without the held-out
    rows: each cross-validation fold then fits the effects on signatures its held-out rows
    did not pick."""
    n = r.size
    prior = prob.param_prior_sd
    tune = _joint_fit(r, Jw, Sw, prior, [])
    designs = {"baseline": (np.zeros((n, 0)), np.zeros(0)),
               "tuning": _design(Jw, Sw, prior, [])}
    in_sample = {"G_baseline": float(r @ r) / n,
                 "G_tuning": _gap(tune["chi2"], tune["dof"])}
    fit = tune
    if chosen:
        designs["effect"] = _design(Jw, Sw, prior, chosen)
        fit = _joint_fit(r, Jw, Sw, prior, chosen)
        in_sample["G_effect"] = _gap(fit["chi2"], fit["dof"])
        in_sample["shrinkage"] = 1.0 - in_sample["G_effect"] / in_sample["G_tuning"]
        designs["alone"] = _alone_design(Sw, chosen)
        alone = ridge_fit(r, *designs["alone"])
        in_sample["G_alone"] = _gap(alone["chi2"], n - alone["hat_trace"])
    folded = designs
    if chosen and fold_Sw is not None:
        def folded(held):
            Sf = fold_Sw(held)
            return {**designs, "effect": _design(Jw, Sf, prior, chosen),
                    "alone": _alone_design(Sf, chosen)}
    cv = {"leave_one_node_out": _cross_validate(r, folded, _fold_masks(prob.keys, "node")),
          "leave_one_test_out": _cross_validate(r, folded, _fold_masks(prob.keys, "test"))}
    rows = [row for scheme in cv.values() if scheme for row in scheme["folds"]]
    pooled = _pool(rows, designs) if rows else None
    band = 2.0 * math.sqrt(2.0 / max(tune["dof"], 1.0))  # SD of chi2/dof is sqrt(2/dof)
    return {"named": [prob.effect_names[j] for j in chosen], "in_sample": in_sample,
            "cross_validation": cv, "pooled_heldout": pooled,
            "heldout_shrinkage": pooled["shrinkage"] if pooled else None,
            "noise_floor": {"G": 1.0, "band_2sd": [max(0.0, 1.0 - band), 1.0 + band]},
            "fit": {"dtheta": dict(zip(prob.param_names, fit["dtheta"])),
                    "phi": dict(zip(prob.effect_names, fit["phi"])),
                    "dtheta_vector": fit["dtheta"], "phi_vector": fit["phi"]}}, fit


# --------------------------------------------------------------------------------------------
# The diagnosis


def diagnose(problem, rules=None, fold_signatures=None, **overrides):
    """Where / recalibration / which / how far / verdict of one GapProblem (or dict).

    ``rules`` is a Rules (default thresholds when None); keyword overrides replace single
    fields, e.g. ``diagnose(p, max_effects=1)``. Observables with NaN y_meas are dropped and
    listed under where.dropped. ``fold_signatures(rows)``, if given, returns S (all rows) with
    the effects' columns chosen on the rows marked in ``rows`` alone (choose_branches on
    them): the held-out cross-validation then uses, in each fold, the columns its training
    rows chose. Returns plain JSON types (NaN and inf become None).
    """
    rules = dataclasses.replace(rules or Rules(), **overrides)
    full = _as_problem(problem)
    mask = full.measured_mask()
    prob = full.subset(mask)
    if prob.y_meas.size == 0:
        raise ValueError("no measured observables")
    r, Jw, Sw = prob.whitened()
    where = _where(prob, r, rules.alpha)
    where["dropped"] = [k for k, m in zip(full.keys, mask) if not m]
    recal = _recalibration(r, Jw, prob, rules.alpha)
    which, chosen, steps = _which(r, Jw, Sw, prob, rules)
    fold_Sw = None
    if fold_signatures is not None:
        index, w = np.flatnonzero(mask), 1.0 / prob.sigma_tot

        def fold_Sw(held):
            train = np.zeros(mask.size, dtype=bool)
            train[index[~held]] = True
            return np.asarray(fold_signatures(train), dtype=float)[mask] * w[:, None]
    how_far, fit = _how_far(r, Jw, Sw, prob, chosen, fold_Sw)
    verdict = _verdict(where, recal, steps, chosen, fit, prob.effect_names, rules)
    return _jsonable({"param_names": prob.param_names, "effect_names": prob.effect_names,
                      "rules": dataclasses.asdict(rules), "where": where,
                      "recalibration": recal, "which": which, "how_far": how_far,
                      "verdict": verdict})


def _jsonable(obj):
    """Plain JSON types: numpy scalars/arrays to floats/lists, NaN/inf to None, keys to str."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


# --------------------------------------------------------------------------------------------
# Helpers for a driver (prediction, nonlinear refinement)


def apply_fit(y0, J, S, dtheta, phi):
    """The linear prediction y0 + J dtheta + S phi (phi over all k effects, 0 = absent)."""
    return (np.asarray(y0, dtype=float) + np.asarray(J, dtype=float) @ np.asarray(dtheta)
            + np.asarray(S, dtype=float) @ np.asarray(phi))


def _effect_indices(prob, named):
    return [n if isinstance(n, (int, np.integer)) else prob.effect_names.index(n)
            for n in named]


def linear_fit(problem, named=(), nonnegative=None):
    """Joint MAP fit of theta and the named effects' phi on the measured rows.

    Effects in ``nonnegative`` (a scatter, which cannot be negative; None: the problem's
    ``nonnegative_effects``) are held at phi >= 0: an
    effect whose free fit lands below 0 is fixed at 0 and the rest refitted without it, so
    that theta is the best fit given the bound, not the free fit's theta with phi cut off
    afterwards. With at most one such effect named (the catalogue has one) this is the exact
    bound-constrained optimum of the quadratic objective (the optimum of a convex quadratic
    whose free minimum violates one bound lies on that bound).

    Returns numpy arrays: dtheta (p,), dtheta_se, phi (k,) (0 for effects not named), phi_se,
    chi2 (data part), penalty (prior part) and dof = n - hat-matrix trace.
    """
    prob = _as_problem(problem)
    prob = prob.subset(prob.measured_mask())
    r, Jw, Sw = prob.whitened()
    chosen = _effect_indices(prob, named)
    bounded = set(_effect_indices(prob, prob.nonnegative_effects if nonnegative is None
                                  else nonnegative))
    while True:
        fit = _joint_fit(r, Jw, Sw, prob.param_prior_sd, chosen)
        below = [j for j in chosen if j in bounded and fit["phi"][j] < 0.0]
        if not below:
            return fit
        chosen = [j for j in chosen if j not in below]


def refine_step(problem, y_at_point, dtheta, phi, named=(), nonnegative=None):
    """One frozen-Jacobian Gauss-Newton step (Nocedal & Wright 2006, ch. 10).

    The driver simulates at (theta* + dtheta, phi), obtaining y_at_point; the model is then
    relinearised there, y ~ y_at_point + J (dtheta' - dtheta) + S (phi' - phi), and refitted
    for the absolute (dtheta', phi'), so the prior stays centred on the calibrated theta*.
    In a linear world one step from anywhere lands on ``linear_fit``. ``nonnegative`` as
    there.
    """
    prob = _as_problem(problem)
    y_lin = np.asarray(y_at_point, dtype=float) - prob.J @ np.asarray(dtheta, dtype=float) \
        - prob.S @ np.asarray(phi, dtype=float)
    return linear_fit(dataclasses.replace(prob, y0=y_lin), named, nonnegative)


def secant_update(problem, step_theta, step_phi, dy, named=()):
    """The linearisation corrected by one simulated step: Broyden's (1965) rank-one update
    of [J S] so that it maps the step onto the simulated change dy exactly, and is unchanged
    on every direction orthogonal to the step.

    Fracture responses bend away from the baseline's finite differences, so a Gauss-Newton
    step with the frozen Jacobian can land short or overshoot again and again; the secant
    along the path already simulated is the cheapest better slope (no extra simulation).
    Steps are measured in units of each parameter's prior SD and each effect's plausible
    range, so that ln-parameters and magnitudes weigh alike (Dennis & Schnabel 1996,
    ch. 8.1, scaled Broyden). Only the parameters and the named effects move; the other
    columns stay. Rows where dy is not finite keep their slopes.
    """
    prob = _as_problem(problem)
    p = len(prob.param_names)
    idx = _effect_indices(prob, named)
    scale = np.concatenate([np.where(np.isfinite(prob.param_prior_sd), prob.param_prior_sd, 1.0),
                            np.where(np.isfinite(prob.effect_ranges[idx]),
                                     prob.effect_ranges[idx], 1.0)])
    dx = np.concatenate([np.asarray(step_theta, dtype=float),
                         np.asarray(step_phi, dtype=float)[idx]])
    norm2 = float(np.sum((dx / scale) ** 2))
    if norm2 == 0.0:
        return prob
    A = np.hstack([prob.J, prob.S[:, idx]])
    dy = np.asarray(dy, dtype=float)
    rows = np.isfinite(dy)
    A[rows] += np.outer(dy[rows] - A[rows] @ dx, dx / scale ** 2) / norm2
    S = prob.S.copy()
    S[:, idx] = A[:, p:]
    return dataclasses.replace(prob, J=A[:, :p], S=S)


def choose_branches(problem, S_pos, S_neg, branched, positive_only=None):
    """Each effect in ``branched`` given the branch of its piecewise-linear response that the
    data call for: ``S_pos`` (n, k) is dy/dphi for phi > 0, ``S_neg`` for phi < 0 (the secants
    to the simulated +step and -step points; the problem's own S, their mean, is the central
    difference). Either may be a list of such arrays: candidate chords of that side (to the
    step, to the plausible magnitude), the best taken. Effects in ``positive_only`` (a
    scatter; None: the problem's ``nonnegative_effects``) take a phi > 0 column only.

    A fracture response is seldom symmetric about the baseline: a strength gradient of one
    sign switches a specimen's fracture path and of the other does not, so the central
    difference can point away from both sides, and an effect on its kinked side goes unnamed.
    Fitting phi over the piecewise-linear model (the straight lines through the three
    simulated points) is a one-parameter fit like the central one: its optimum is the better
    of the two branches fitted with phi held to the branch's sign, theta profiled out as
    everywhere (ridge prior). A branch whose fitted phi has the wrong sign has its optimum at
    phi = 0 and is not a candidate; with none, the problem's column is kept.

    Returns the problem with the chosen columns and {effect name: "+" or "-" (with the
    candidate's index after the first, e.g. "+1"), or None}.
    """
    prob = _as_problem(problem)
    mask, sub, root = _tuning_metric(prob)
    r, _, _ = sub.whitened()
    w = (1.0 / sub.sigma_tot)[:, None]
    sides = [(label, sign, list(c) if isinstance(c, (list, tuple)) else [c])
             for label, sign, c in (("+", 1.0, S_pos), ("-", -1.0, S_neg))]
    one_sided = set(_effect_indices(prob, prob.nonnegative_effects if positive_only is None
                                    else positive_only))
    S = prob.S.copy()
    labels = {prob.effect_names[j]: None for j in _effect_indices(prob, branched)}
    best = dict.fromkeys(labels, 0.0)
    for sign_label, sign, columns in sides:
        for i, cols in enumerate(columns):
            cols = np.asarray(cols, dtype=float)
            sc = _effect_scores(root, r, cols[mask] * w, prob.effect_ranges)
            for j in _effect_indices(prob, branched):
                name = prob.effect_names[j]
                if (sign < 0 and j in one_sided) or not sc["ok"][j] or \
                        not sign * sc["phi"][j] > 0.0 or not sc["delta_chi2"][j] > best[name]:
                    continue
                best[name] = sc["delta_chi2"][j]
                labels[name] = sign_label + (str(i) if i else "")
                S[:, j] = cols[:, j]
    return dataclasses.replace(prob, S=S), labels


def _tuning_metric(prob):
    """(measured mask, the measured rows' problem, M^(1/2) of retuning theta alone)."""
    mask = prob.measured_mask()
    sub = prob.subset(mask)
    _, Jw, _ = sub.whitened()
    return mask, sub, profile_root(*_design(Jw, np.zeros((Jw.shape[0], 0)),
                                            sub.param_prior_sd, []))


def retuned_norm(problem, dy):
    """Whitened length of a change ``dy`` of the observables (measured rows) that no retuning
    of theta absorbs: |M^(1/2) dy_w| in the recalibration's profile metric, the square root
    of min over theta of |dy_w - J_w theta|^2 + the prior penalty. What the diagnosis can see
    of a hidden effect's response, whatever its shape."""
    mask, sub, root = _tuning_metric(_as_problem(problem))
    return float(np.linalg.norm(root @ (np.asarray(dy, dtype=float)[mask] / sub.sigma_tot)))


def chi2_of(problem, y_pred):
    """Whitened chi2 of a prediction on the measured rows (e.g. to accept a nonlinear step)."""
    prob = _as_problem(problem)
    mask = prob.measured_mask()
    z = (prob.y_meas[mask] - np.asarray(y_pred, dtype=float)[mask]) / prob.sigma_tot[mask]
    return float(z @ z)


# --------------------------------------------------------------------------------------------
# Confusion matrix over synthetic twins


def _true_label(case):
    return "+".join(case.get("true") or []) or NONE_LABEL


def _named_label(case):
    named = case.get("named") or []
    if named:
        return named[0]
    status = case.get("status")
    return NONE_LABEL if status is None or status in NO_GAP_STATUSES else UNNAMED_LABEL


def _magnitude_ratios(cases):
    """Recovered / true magnitude per injected effect (None when the effect was not named)."""
    ratios = {}
    for case in cases:
        recovered = case.get("recovered") or {}
        for name, true_value in (case.get("true_magnitude") or {}).items():
            if not true_value:
                continue
            got = recovered.get(name)
            ratios.setdefault(name, []).append(None if got is None else got / true_value)
    return ratios


def interval_coverage(cases):
    """How often the linear verdict's 95 % intervals hold the true magnitude, over the hidden
    effects of synthetic twins that the verdict named, with the plain SE and with SE x S
    (``birge_factor``). Each case: "true_magnitude" {name: phi}, "recovered_linear" {name:
    phi_hat}, "recovered_linear_se" and "recovered_linear_se_scaled" {name: SE}. Returns n,
    the number held by each interval and the RMS of z = (phi_hat - phi) / SE for each (near 1
    where the SEs describe the errors)."""
    z_plain, z_scaled = [], []
    for case in cases:
        got = case.get("recovered_linear") or {}
        for name, true_value in (case.get("true_magnitude") or {}).items():
            if name not in got or name not in (case.get("recovered_linear_se") or {}):
                continue
            err = got[name] - true_value
            z_plain.append(err / case["recovered_linear_se"][name])
            z_scaled.append(err / case["recovered_linear_se_scaled"][name])
    rms = lambda z: float(np.sqrt(np.mean(np.square(z)))) if z else None
    held = lambda z: int(np.sum(np.abs(z) <= Z95)) if z else 0
    return {"n": len(z_plain), "held_plain": held(z_plain), "held_scaled": held(z_scaled),
            "rms_z_plain": rms(z_plain), "rms_z_scaled": rms(z_scaled)}


def confusion_matrix(cases, effect_names=None):
    """Counts of (injected effect(s) -> first effect named) over synthetic-twin cases.

    Each case: {"true": [names] ([] = none), "named": [names], optional "status" (the verdict
    status; with nothing named it splits column "none" (no gap / tuning) from
    "ambiguous/none-named"), "true_magnitude": {name: phi}, "recovered": {name: phi_hat},
    "heldout_shrinkage": float}. Rows: each effect, each combination injected, "none";
    columns: each effect, "none", "ambiguous/none-named". "Right effect named first": the
    first named effect is one of the injected ones, or nothing is named when none was.
    Magnitude recovery: fraction of injected effects recovered within 25 % of the truth
    (an effect not named counts as not recovered).
    """
    names = list(effect_names or [])
    for case in cases:
        for name in list(case.get("true") or []) + list(case.get("named") or []):
            if name not in names:
                names.append(name)
    combos = [lab for lab in dict.fromkeys(_true_label(c) for c in cases) if "+" in lab]
    rows, cols = names + combos + [NONE_LABEL], names + [NONE_LABEL, UNNAMED_LABEL]
    counts = np.zeros((len(rows), len(cols)), dtype=int)
    right = []
    for case in cases:
        counts[rows.index(_true_label(case)), cols.index(_named_label(case))] += 1
        true, named = case.get("true") or [], case.get("named") or []
        right.append(named[0] in true if named else not true)
    ratios = _magnitude_ratios(cases)
    flat = [x for v in ratios.values() for x in v]
    within = [x is not None and abs(x - 1.0) <= 0.25 for x in flat]
    shrink = [c["heldout_shrinkage"] for c in cases if c.get("heldout_shrinkage") is not None]
    with_effect = [ok for ok, c in zip(right, cases) if c.get("true")]
    return _jsonable({
        "rows": rows, "columns": cols, "counts": counts, "n_cases": len(cases),
        "accuracy_first": float(np.mean(right)) if right else None,
        "accuracy_first_with_effect": float(np.mean(with_effect)) if with_effect else None,
        "all_named_correct": float(np.mean([set(c.get("named") or []) == set(c.get("true")
                                                                            or [])
                                            for c in cases])) if cases else None,
        "magnitude_ratios": ratios,
        "magnitude_within_25pct": float(np.mean(within)) if within else None,
        "heldout_shrinkage_mean": float(np.mean(shrink)) if shrink else None,
        "heldout_shrinkage_median": float(np.median(shrink)) if shrink else None})


# --------------------------------------------------------------------------------------------
# Report: markdown, JSON, plots


def _save(fig, path):
    fig.tight_layout()
    return figures.save(fig, path, dpi=110)


def _z_grid(observables):
    """z arranged as rows (test, feature) x columns node, NaN where nothing was measured."""
    rows = list(dict.fromkeys((o["key"]["test"], o["key"]["feature"]) for o in observables))
    nodes = sorted({o["key"].get("node") for o in observables} - {None})
    cols = nodes + ([None] if any(o["key"].get("node") is None for o in observables) else [])
    grid = np.full((len(rows), len(cols)), np.nan)
    for o in observables:
        key = o["key"]
        grid[rows.index((key["test"], key["feature"])), cols.index(key.get("node"))] = o["z"]
    return rows, cols, grid


def plot_z_heatmap(diagnosis, path):
    """Heatmap of the baseline z-scores: where the model misses, in noise SDs."""
    rows, cols, grid = _z_grid(diagnosis["where"]["observables"])
    fig, ax = plt.subplots(figsize=(1.2 + 0.9 * len(cols), 1.2 + 0.35 * len(rows)))
    lim = max(3.0, float(np.nanmax(np.abs(grid))) if np.isfinite(grid).any() else 3.0)
    im = ax.imshow(np.ma.masked_invalid(grid), cmap="RdBu_r", vmin=-lim, vmax=lim,
                   aspect="auto")
    for (i, j), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(cols)), ["no node" if c is None else f"node {c}" for c in cols])
    ax.set_yticks(range(len(rows)), [f"{t} {f}" for t, f in rows], fontsize=8)
    fig.colorbar(im, ax=ax, label="z = (measured - baseline) / sigma_tot")
    ax.set_title("baseline residual z-scores")
    return _save(fig, path)


def plot_effect_match(diagnosis, path):
    """Delta BIC and posterior probability of each candidate effect (step 1 of the fit)."""
    effects = diagnosis["which"]["effects"]
    names = [e["effect"] for e in effects]
    bic = [e["delta_bic"] if e["delta_bic"] is not None else 0.0 for e in effects]
    post = diagnosis["which"]["posterior"]
    colors = ["tab:blue" if e["identifiable"] else "0.7" for e in effects]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 0.8 + 0.45 * len(names) + 1.5))
    a1.barh(names, bic, color=colors)
    a1.axvline(diagnosis["rules"]["strong_bic"], color="k", ls=":", lw=0.8,
               label="strong (Kass & Raftery 1995)")
    a1.axvline(0.0, color="k", lw=0.5)
    a1.set_xlabel("Delta BIC vs tuning only (grey: not identifiable)")
    a1.legend(fontsize=7)
    labels = [BASELINE_MODEL] + names
    a2.barh(labels, [post[m] for m in labels], color="tab:green")
    a2.set_xlim(0.0, 1.0)
    a2.set_xlabel("approximate posterior probability")
    for ax in (a1, a2):
        ax.invert_yaxis()
        ax.grid(True, axis="x", alpha=0.3)
    return _save(fig, path)


def plot_confusion(cm, path):
    """Confusion matrix of a synthetic-twin study: injected effect (rows) vs named (columns)."""
    counts = np.asarray(cm["counts"], dtype=float)
    fig, ax = plt.subplots(figsize=(1.5 + 0.9 * len(cm["columns"]),
                                    1.2 + 0.5 * len(cm["rows"])))
    ax.imshow(counts, cmap="Blues", aspect="auto", vmin=0)
    for (i, j), v in np.ndenumerate(counts):
        ax.text(j, i, f"{int(v)}", ha="center", va="center",
                color="white" if v > counts.max() / 2 else "black")
    ax.set_xticks(range(len(cm["columns"])), cm["columns"], rotation=30, ha="right")
    ax.set_yticks(range(len(cm["rows"])), cm["rows"])
    ax.set_xlabel("named first")
    ax.set_ylabel("injected")
    acc = cm.get("accuracy_first")
    ax.set_title("right effect named first: " + ("-" if acc is None else f"{acc:.0%}"))
    return _save(fig, path)


def _fmt(x, digits=3):
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def _md_where(d):
    w, rc = d["where"], d["recalibration"]
    groups = [[field, label, g["n"], g["mean_abs_z"], g["rms_z"], g["max_abs_z"]]
              for field, by in w["groups"].items() for label, g in by.items()]
    flagged = [[o["key"]["test"], _node_label(o["key"].get("node")), o["key"]["feature"],
                o["z"], o["holm_significant"]]
               for o in w["observables"] if o["above_2sigma"] or o["holm_significant"]]
    return "\n\n".join([
        "## Where",
        f"Baseline: chi2 = {_fmt(w['chi2'])} on {w['dof']} observables, chi2/dof = "
        f"{_fmt(w['G'])}, p = {_fmt(w['p_value'])}; {w['n_holm_significant']} significant "
        f"after Holm-Bonferroni, {w['n_above_2sigma']} with |z| > 2; "
        f"{len(w['dropped'])} not measured (dropped).",
        _md_table(["group by", "value", "n", "mean abs z", "rms z", "max abs z"], groups),
        _md_table(["test", "node", "feature", "z", "Holm significant"], flagged)
        if flagged else "No observable has |z| > 2.",
        "![z-scores](z_heatmap.png)",
        f"Recalibration (theta only, ridge): chi2 = {_fmt(rc['chi2'])}, dof = "
        f"{_fmt(rc['dof'])}, chi2/dof = {_fmt(rc['G'])}, p = {_fmt(rc['p_value'])}.",
        _md_table(["parameter", "dtheta", "SE"],
                  [[k, v, rc["dtheta_se"][k]] for k, v in rc["dtheta"].items()])])


def _md_which(d):
    wh = d["which"]
    rows = [[e["effect"], e["identifiability"], e["detectability"], e["phi_hat"], e["se"],
             f"[{_fmt(e['ci95'][0])}, {_fmt(e['ci95'][1])}]", e["delta_chi2"], e["delta_bic"],
             wh["posterior"][e["effect"]],
             f"{e['main_specimen']} ({100 * e['main_specimen_share']:.0f} %)"
             if e.get("main_specimen") else "-"] for e in wh["effects"]]
    pairs = ", ".join(f"{p['a']} / {p['b']} ({p['abs_cos']:.3f})"
                      for p in wh["confusable_pairs"]) or "none"
    steps = [[i + 1, ", ".join(s["given"]) or "-", s["best"], s["best_delta_bic"],
              s["outcome"], s["reason"]] for i, s in enumerate(wh["sparse_fit"]["steps"])]
    return "\n\n".join([
        "## Which",
        _md_table(["effect", "identifiability", "detectability", "phi hat", "SE", "95 % CI",
                   "Delta chi2", "Delta BIC", "posterior",
                   "main specimen (share of |s_perp|^2)"], rows),
        f"Posterior of '{BASELINE_MODEL}': {_fmt(wh['posterior'][BASELINE_MODEL])}. "
        f"Confusable pairs (|cos| > {d['rules']['confusable_cos']:g}): {pairs}.",
        _md_table(["step", "given", "best", "Delta BIC", "outcome", "reason"], steps),
        "![effect match](effect_match.png)"])


def _md_how_far(d):
    hf = d["how_far"]
    cv = hf["cross_validation"]
    cols = [hf["in_sample"], cv["leave_one_node_out"], cv["leave_one_test_out"],
            hf["pooled_heldout"]]
    rows = [[label] + [(c or {}).get(key) for c in cols]
            for label, key in (("baseline", "G_baseline"), ("tuning only", "G_tuning"),
                               ("tuning + " + (", ".join(hf["named"]) or "no effect"),
                                "G_effect"),
                               ((", ".join(hf["named"]) or "no effect") + " alone "
                                "(parameters as calibrated)", "G_alone"),
                               ("shrinkage against tuning only", "shrinkage"),
                               ("tuning + effect against the baseline", "effect_vs_baseline"),
                               ("effect alone against the baseline", "alone_vs_baseline"))]
    band = hf["noise_floor"]["band_2sd"]
    return "\n\n".join([
        "## How far",
        _md_table(["G = chi2/dof", "in sample", "leave one node out", "leave one test out",
                   "pooled held-out"], rows),
        f"Noise floor: G = 1 (2 SD band about [{_fmt(band[0])}, {_fmt(band[1])}] in sample)."])


def _md_verdict(d):
    v = d["verdict"]
    ci = lambda c: f"[{_fmt(c[0])}, {_fmt(c[1])}]"
    rows = [[k, x, v["magnitude_se"][k], ci(v["magnitude_ci95"][k]),
             v["magnitude_se_scaled"][k], ci(v["magnitude_ci95_scaled"][k])]
            for k, x in v["magnitudes"].items()]
    parts = ["## Verdict", f"**{v['status']}**" + (f": {', '.join(v['named'])}"
                                                    if v["named"] else ""),
             v["reason"]]
    if rows:
        parts.append("S = sqrt(chi2/dof) after the fit when above 1 (Birge 1932): the misfit "
                     "the fit leaves widens the magnitude's uncertainty by S (the blind tests' "
                     "report gives how often either interval holds the truth).")
        parts.append(_md_table(["effect", "magnitude", "SE", "95 % CI",
                                f"SE x S (S = {_fmt(v['se_scale_factor'])})", "95 % CI x S"],
                               rows))
    return "\n\n".join(parts)


def write_report(diagnosis, out_dir, title, extra_md=""):
    """gap_report.md (Where / Which / How far / Verdict), gap.json and the two PNGs.

    Returns the paths written.
    """
    os.makedirs(out_dir, exist_ok=True)
    paths = {"json": os.path.join(out_dir, "gap.json"),
             "markdown": os.path.join(out_dir, "gap_report.md"),
             "z_heatmap": plot_z_heatmap(diagnosis, os.path.join(out_dir, "z_heatmap.png")),
             "effect_match": plot_effect_match(diagnosis,
                                               os.path.join(out_dir, "effect_match.png"))}
    with open(paths["json"], "w") as f:
        json.dump(diagnosis, f, indent=1, allow_nan=False)
    v = diagnosis["verdict"]
    md = [f"# {title}", f"Verdict: **{v['status']}**. {v['reason']}", _md_where(diagnosis),
          _md_which(diagnosis), _md_how_far(diagnosis), _md_verdict(diagnosis)]
    if extra_md:
        md.append(extra_md.strip())
    with open(paths["markdown"], "w") as f:
        f.write("\n\n".join(md) + "\n")
    return paths
