#!/usr/bin/python3
"""Sim-to-real gap diagnosis of the corn-stalk model: where the simulation misses the test
bench, which unmodelled effect causes it, and how far the gap shrinks once it is added.

    stalkdem gap paper --out out/gap_paper        # the paper's Table 2 (and the crusher time)
    stalkdem gap blind --out out/gap_blind        # blind tests on synthetic twins
    stalkdem gap blind --small --out DIR          # the small campaign ctest runs
    (or /usr/bin/python3 runs/gap/gap.py ...; under mpiexec the cases run over the ranks)

Both start from the calibrated baseline (runs/paper/calibrated_parameters.json) and the
effects library (runs/gap/effects.py, `stalkdem effects`). First the signatures: the baseline,
each calibration parameter x exp(0.1) (the Jacobian that recalibration can absorb), each effect at
its signature step, and baselines under 2 % bond-strength perturbations (the simulation's own
scatter). Then postproc/gap_analysis.py: residuals scaled by the replicate scatter, the
effects' projected signatures, the sparse fit and model comparison, the verdict. Then "how
far" with full simulations: the recalibrated model with the named effect(s) is simulated
(and, for the paper's data, every held-out fold's refit too).

Every simulation is kept under OUT/runs and reused; a killed study resumes. See
runs/gap/README.md for the method, the effects and the results.
"""

import argparse
import concurrent.futures as cf
import dataclasses
import json
import math
import os
import random
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))

import numpy as np  # noqa: E402

import cli_args  # noqa: E402
import effects  # noqa: E402
import gap_analysis as ga  # noqa: E402
import study  # noqa: E402

SMALL = study.Scope(tests=("impact", "compression"), nodes=(2, 6),
                    params=("kn_lower", "kn_upper", "kn_pulp"), effects=("rate", "moisture"),
                    noise_members=1)
# Trust region of a fitted step: |change of ln(parameter)| <= 1 (a factor e either way); the
# linearisation measured with +10 % steps says little about larger ones.
MAX_LOG_STEP = 1.0


# ---------------------------------------------------------------------------------------------
# Signatures


def two_sided(name):
    """Signed effects get a central difference (+-step: the response of a fracture test is
    rarely symmetric, and the truth may lie on either side); a scatter (weibull) cannot be
    negative and gets a one-sided one."""
    return not effects.CATALOGUE[name].scatter


def signature_models(scope):
    """Baseline, parameter steps, effect steps (+, then - for the two-sided ones), noise."""
    base = study.model()
    params = [study.model({p: scope.param_step}) for p in scope.params]
    plus = [study.model(effect_magnitudes={e: effects.CATALOGUE[e].step}) for e in scope.effects]
    minus = [study.model(effect_magnitudes={e: -effects.CATALOGUE[e].step})
             for e in scope.effects if two_sided(e)]
    noise = [study.model(noise_seed=k + 1) for k in range(scope.noise_members)]
    return [base] + params + plus + minus + noise + far_models(scope)


def far_models(scope):
    """With scope.far_chords: each effect at +plausible, then the signed ones at -plausible."""
    if not scope.far_chords:
        return []
    reach = {e: effects.CATALOGUE[e].plausible for e in scope.effects}
    return [study.model(effect_magnitudes={e: reach[e]}) for e in scope.effects] + \
        [study.model(effect_magnitudes={e: -reach[e]}) for e in scope.effects if two_sided(e)]


def far_columns(scope, y0, far_ys):
    """Chords from the baseline to +-plausible per effect: (phi > 0, phi < 0), one-sided
    effects the same chord twice; None without far runs."""
    if not far_ys:
        return None
    y0 = np.asarray(y0, dtype=float)
    e = len(scope.effects)
    minus_at, pos, neg = e, [], []
    for j, name in enumerate(scope.effects):
        reach = effects.CATALOGUE[name].plausible
        pos.append((np.asarray(far_ys[j], dtype=float) - y0) / reach)
        if two_sided(name):
            neg.append((y0 - np.asarray(far_ys[minus_at], dtype=float)) / reach)
            minus_at += 1
        else:
            neg.append(pos[-1])
    return np.array(pos).T, np.array(neg).T


def effect_columns(scope, ys):
    """Signature columns dy/dphi from the effect runs of signature_models(): the central
    difference (used to name effects), the one-sided secants towards +step and -step (used to
    refit a named effect on the side its magnitude lies), and where the noise runs start."""
    p, e = len(scope.params), len(scope.effects)
    y0 = np.asarray(ys[0])
    minus_at, central, plus, minus = 1 + p + e, [], [], []
    for j, name in enumerate(scope.effects):
        step = effects.CATALOGUE[name].step
        up = np.asarray(ys[1 + p + j])
        plus.append((up - y0) / step)
        if two_sided(name):
            down = np.asarray(ys[minus_at])
            central.append((up - down) / (2 * step))
            minus.append((y0 - down) / step)
            minus_at += 1
        else:
            central.append(plus[-1])
            minus.append(plus[-1])
    return np.array(central).T, minus_at, np.array(plus).T, np.array(minus).T


def simulation_noise(keys, y0, members, prior_members=None):
    """Per observable: the simulation's scatter. A member differs from the baseline by two
    realisations' noise, so a relative variance is mean((member - baseline) / baseline)^2 / 2.
    It is pooled over the nodes of each (test, feature); with ``prior_members`` = d0 each
    specimen's own estimate (d = len(members) degrees of freedom) is shrunk towards that pool
    as Smyth's (2004) moderated variance, (d s^2 + d0 s0^2) / (d + d0): a specimen whose
    fracture path switches under the perturbations (bending at node 6 moves its roughness by
    21 %, node 8 by 0.5 %) gets its own larger noise instead of lending it to the others.
    Returns the SD per observable and the pooled relative SDs."""
    groups, own = {}, []
    for i, k in enumerate(keys):
        rel2 = [((m[i] - y0[i]) / y0[i]) ** 2 if y0[i] != 0 else 0.0 for m in members]
        groups.setdefault((k["test"], k["feature"]), []).extend(rel2)
        own.append(sum(rel2) / len(rel2) / 2.0 if rel2 else 0.0)
    var = {g: sum(v) / len(v) / 2.0 for g, v in groups.items()}
    rel_sd = {g: math.sqrt(v) for g, v in var.items()}
    d = len(members)
    out = []
    for i, k in enumerate(keys):
        pooled = var[(k["test"], k["feature"])]
        v = pooled if prior_members is None or d == 0 else \
            (d * own[i] + prior_members * pooled) / (d + prior_members)
        out.append(math.sqrt(v) * abs(y0[i]))
    return out, rel_sd


def usable_rows(ys):
    """Rows every evaluation gives a finite, non-zero value for (a curve without a post-peak
    part has drop 0 and no relative scatter)."""
    arr = np.asarray(ys, dtype=float)
    return np.all(np.isfinite(arr), axis=0) & np.all(arr != 0, axis=0)


def write_file(ev, path, text):
    """Only rank 0 writes (under mpiexec every rank runs the same study)."""
    if ev.root:
        with open(path, "w") as f:
            f.write(text)


def signatures(ev, scope, out_dir):
    """The linearisation at the calibrated baseline; cached in OUT/signatures.json."""
    models = signature_models(scope)
    t0 = time.time()
    ys = ev(models)
    keep = usable_rows(ys)
    keys = [k for k, ok in zip(scope.keys(), keep) if ok]
    ys = [list(np.asarray(y)[keep]) for y in ys]
    y0 = ys[0]
    p = len(scope.params)
    J = [[(ys[1 + j][i] - y0[i]) / scope.param_step for j in range(p)] for i in range(len(keys))]
    S, noise_at, S_plus, S_minus = effect_columns(scope, ys)
    far_at = noise_at + scope.noise_members
    sigma_sim, rel_sd = simulation_noise(keys, y0, ys[noise_at:far_at],
                                         scope.noise_prior_members)
    far = far_columns(scope, y0, ys[far_at:])
    spread = scatter_spread(ev, scope, keep)
    sigma_real = realisation_noise(spread)
    sig = {"keys": keys, "keep": [bool(x) for x in keep], "y0": y0, "J": J, "S": S.tolist(),
           "S_plus": S_plus.tolist(), "S_minus": S_minus.tolist(),
           **({} if far is None else {"S_far_pos": far[0].tolist(), "S_far_neg": far[1].tolist()}),
           "sigma_sim": sigma_sim,
           **({} if sigma_real is None else {"sigma_realisation": sigma_real}),
           **({} if not spread else {"scatter_spread": spread}),
           "sim_noise_relative": {f"{t}:{f}": v for (t, f), v in rel_sd.items()},
           "param_names": list(scope.params), "effect_names": list(scope.effects),
           "param_prior_sd": [scope.param_prior_sd] * p,
           "effect_ranges": [effects.CATALOGUE[n].plausible for n in scope.effects],
           "models": models, "wall_seconds": time.time() - t0}
    write_file(ev, os.path.join(out_dir, "signatures.json"),
               json.dumps(sig, indent=1, default=float))
    return sig


def scatter_spread(ev, scope, keep):
    """With Scope.realisations > 1: per scatter effect, its chords (the signature step and,
    with far chords, its plausible magnitude) and at each the SD between realisations on the
    kept rows: what the scatter makes specimens differ by."""
    spread = getattr(ev, "spread", {})
    out = {}
    for name in scope.effects:
        e = effects.CATALOGUE[name]
        if not e.scatter or scope.realisations <= 1:
            continue
        chords = []
        for c in (e.step, e.plausible):
            sd = spread.get(study.model_id(study.model(effect_magnitudes={name: c})))
            if sd is not None:
                chords.append([c, list(np.asarray(sd, dtype=float)[np.asarray(keep)])])
        if chords:
            out[name] = {"chords": chords, "realisations": scope.realisations}
    return out


def realisation_noise(spread):
    """Per kept observable, the SD of a K-realisation mean of a scatter: the mean over the
    scatter chords (scatter_spread) of their variance between realisations, / K; None without
    any. Added to the simulation noise: a model with a scatter predicts a mean over K stalks,
    which scatters as any such mean does."""
    runs = [sd for s in spread.values() for _, sd in s["chords"]]
    if not runs:
        return None
    k = next(iter(spread.values()))["realisations"]
    return list(np.sqrt(np.mean(np.asarray(runs, dtype=float) ** 2, axis=0) / k))


def relative_chords(spread, y0):
    """scatter_spread's chords with each SD relative to the baseline's value."""
    return [(c, np.asarray(sd, dtype=float) / np.abs(np.asarray(y0, dtype=float)))
            for c, sd in spread["chords"]]


def replicate_scatter(scope, sig, path=None):
    """study.table2_replicate_scatter on the kept rows."""
    sd, n = study.table2_replicate_scatter(scope, path)
    return kept(sig, sd), kept(sig, n)


def scatter_check(sig, d, y_meas, replicates):
    """Each scatter effect's linear magnitude (its single-effect fit, held at >= 0) against
    the measured replicate scatter (gap_analysis.scatter_consistency)."""
    out = {}
    for name, spread in sig.get("scatter_spread", {}).items():
        row = next(e for e in d["which"]["effects"] if e["effect"] == name)
        phi = max(0.0, row["phi_hat"])
        out[name] = ga.scatter_consistency(relative_chords(spread, sig["y0"]),
                                           spread["realisations"], y_meas, *replicates, phi)
    return out


def scatter_md(check, keys):
    if not check:
        return ""
    lines = ["## A scatter against the replicate scatter", "",
             "A strength scatter makes the specimens of one test and node differ by itself "
             "(the SD between its realisations in the signature runs); other causes only add "
             "to that, so the measured replicate scatter bounds the scatter's magnitude. Per "
             "specimen p = P(F <= s^2 / sigma^2), s the replicates' SD, sigma the scatter's "
             "own at the magnitude (F on n - 1 and K - 1 degrees of freedom), combined over "
             "the specimens by Fisher's method (gap_analysis.scatter_consistency).", ""]
    for name, c in check.items():
        bound = f"{c['max_consistent']:.3g}" + (" (the end of the scan)"
                                                if c["max_consistent"] >= 1.0 else "")
        lines.append(f"- `{name}` at its linear magnitude {c['magnitude']:+.3g}: p = "
                     f"{c['p']:.3g} ({'refuted' if c['refuted'] else 'consistent'}); the "
                     f"largest magnitude the replicates allow (p >= 0.05): {bound}.")
        lines += ["", "| specimen | measured replicate CoV | the scatter's own at that magnitude "
                  "| p |", "|---|---|---|---|"]
        for i, m, sd, p in zip(c["rows"], c["measured_relative_sd"], c["predicted_relative_sd"],
                               c["row_p"]):
            lines.append(f"| {keys[i]['test']} node {keys[i]['node']} | {100 * m:.1f} % | "
                         f"{100 * sd:.1f} % | {p:.2g} |")
        lines.append("")
    return "\n".join(lines)


def problem(sig, y_meas, sigma):
    sim = sig["sigma_sim"]
    if "sigma_realisation" in sig:
        sim = list(np.hypot(sim, sig["sigma_realisation"]))
    return ga.GapProblem(keys=sig["keys"], y_meas=y_meas, sigma=sigma, y0=sig["y0"],
                         J=sig["J"], S=sig["S"], param_names=sig["param_names"],
                         effect_names=sig["effect_names"], param_prior_sd=sig["param_prior_sd"],
                         effect_ranges=sig["effect_ranges"], sigma_sim=sim,
                         nonnegative_effects=one_sided(sig["effect_names"]))


def kept(sig, full_vector):
    return [v for v, ok in zip(full_vector, sig["keep"]) if ok]


# ---------------------------------------------------------------------------------------------
# Full-simulation checks


def fitted_model(sig, point, named):
    """The model of a fit point: ln-parameter changes and the named effects' phi."""
    dtheta = dict(zip(sig["param_names"], (float(v) for v in point["dtheta"])))
    phi = {n: float(point["phi"][sig["effect_names"].index(n)]) for n in named}
    return study.model(dtheta, phi)


def one_sided(names):
    """The effects that cannot be negative (a scatter): the problem's nonnegative_effects,
    which the naming, the fits and the branch choice hold at phi >= 0."""
    return [n for n in names if not two_sided(n)]


def clipped(fit, effect_names):
    """A fit's point with every ln-parameter change clipped to the trust region, and every
    one-sided effect (a scatter) at no less than 0 (the deck refuses a negative one; the fits
    hold that bound already, this guards a point from elsewhere)."""
    phi = np.asarray(fit["phi"], dtype=float).copy()
    for j, name in enumerate(effect_names):
        if not two_sided(name):
            phi[j] = max(0.0, phi[j])
    return {"dtheta": np.clip(np.asarray(fit["dtheta"], dtype=float), -MAX_LOG_STEP,
                              MAX_LOG_STEP), "phi": phi}


def gap_of(prob, y_pred, mask=None):
    """G = chi2 / n of a prediction over the measured rows (within `mask` if given)."""
    m = prob.measured_mask() if mask is None else (prob.measured_mask() & mask)
    z = (prob.y_meas[m] - np.asarray(y_pred, dtype=float)[m]) / prob.sigma_tot[m]
    return float(z @ z) / max(1, int(m.sum()))


def branch_columns(sig):
    """(dy/dphi for phi > 0, for phi < 0) per effect: the secants to the simulated +step and
    -step points. S_plus runs to phi = step, so for an effect whose step is negative (nodes,
    anisotropy) it is the phi < 0 branch."""
    plus, minus = np.asarray(sig["S_plus"], dtype=float), np.asarray(sig["S_minus"], dtype=float)
    pos, neg = plus.copy(), minus.copy()
    for j, name in enumerate(sig["effect_names"]):
        if effects.CATALOGUE[name].step < 0:
            pos[:, j], neg[:, j] = minus[:, j], plus[:, j]
    return pos, neg


def candidates(sig):
    """Per sign, the columns a named effect may take: the secants to +-step, and with far
    runs the chords to +-plausible. Returns (phi > 0 list, phi < 0
    list, the effects that choose)."""
    pos, neg = branch_columns(sig)
    pos, neg = [pos], [neg]
    choosing = [n for n in sig["effect_names"] if two_sided(n)]
    if "S_far_pos" in sig:
        pos.append(np.asarray(sig["S_far_pos"], dtype=float))
        neg.append(np.asarray(sig["S_far_neg"], dtype=float))
        choosing = list(sig["effect_names"])
    return pos, neg, choosing


def branched(sig, prob, names=None):
    """The problem with each effect's signature on the branch of its piecewise-linear
    response that the data call for (gap_analysis.choose_branches; `names`: only these),
    and the branches."""
    pos, neg, choosing = candidates(sig)
    chosen = [n for n in choosing if names is None or n in names]
    return ga.choose_branches(prob, pos, neg, chosen)


def sided(sig, prob, named):
    """The problem with each named effect's signature on the side where the linear fit puts
    its magnitude (the truth lies there; the central difference averages in the other side's
    curvature): the column it has if that is one of the side's candidates (a chord chosen by
    branched()), else the side's secant to its step."""
    phi = ga.linear_fit(prob, named)["phi"]
    S = np.array(prob.S, dtype=float)
    pos, neg, _ = candidates(sig)
    for n in named:
        j = sig["effect_names"].index(n)
        side = pos if phi[j] >= 0 else neg
        if not any(np.array_equal(S[:, j], c[:, j]) for c in side):
            S[:, j] = side[0][:, j]
    return dataclasses.replace(prob, S=S)


def refine(ev, sig, prob, named, iterations):
    """Recalibrate (theta and the named effects' phi) with full simulations: the linear fit,
    then Gauss-Newton steps (gap_analysis.refine_step), each point simulated. Before each
    step the slopes are corrected by the secant of the step just simulated
    (gap_analysis.secant_update; the first from the simulated baseline prob.y0 at the origin),
    which costs no simulation. Returns the best simulated point, its gap and the history."""
    if named:
        prob = sided(sig, prob, named)
    point = clipped(ga.linear_fit(prob, named), sig["effect_names"])
    history, best = [], None
    prev = (np.zeros(len(prob.param_names)), np.zeros(len(prob.effect_names)), prob.y0)
    for it in range(iterations + 1):
        m = fitted_model(sig, point, named)
        y = kept(sig, ev([m])[0])
        prob = ga.secant_update(prob, point["dtheta"] - prev[0], point["phi"] - prev[1],
                                np.asarray(y, dtype=float) - prev[2], named)
        prev = (point["dtheta"], point["phi"], np.asarray(y, dtype=float))
        entry = {"model": m, "G": gap_of(prob, y), "y": y,
                 "magnitudes": {n: float(point["phi"][sig["effect_names"].index(n)])
                                for n in named}}
        history.append(entry)
        if best is None or entry["G"] < best["G"]:
            best = entry
        if it < iterations:
            point = clipped(ga.refine_step(prob, y, point["dtheta"], point["phi"], named),
                            sig["effect_names"])
    return {"best": best, "history": [{k: h[k] for k in ("model", "G", "magnitudes")}
                                      for h in history]}


def staged_naming(ev, sig, prob, d, iterations, max_effects=2):
    """Effects named one at a time, each after the previous ones were refitted with full
    simulations: a further effect must explain what is left at the simulated refit, not the
    linearisation's error (fracture responses bend away from their secants, and a second
    signature would otherwise soak up that curvature). Returns the names, the final refit
    (refine()) and the stages."""
    named = list(d["verdict"]["named"][:1])
    if not named:
        return [], None, []
    fit = refine(ev, sig, prob, named, iterations)
    stages = [{"named": list(named), "G": fit["best"]["G"], "magnitudes": fit["best"]["magnitudes"]}]
    while len(named) < max_effects:
        # The branches of the effects not named yet are chosen again for what is left.
        at_refit, _ = branched(
            sig, dataclasses.replace(prob, y0=np.asarray(fit["best"]["y"], dtype=float)),
            [n for n in sig["effect_names"] if n not in named])
        v = ga.diagnose(at_refit, max_effects=1)["verdict"]
        stages[-1]["next"] = {k: v[k] for k in ("status", "named", "reason")}
        new = [n for n in v["named"] if n not in named]
        if not new:
            break
        trial = refine(ev, sig, prob, named + new[:1], iterations)
        # Kept only if the simulated refits say so too: Delta BIC on the full-simulation
        # chi2 of the two refits (Schwarz 1978), the same "strong" bar as the linear step,
        # and a refitted magnitude at least twice its standard error (the refit also moves
        # the parameters: a better chi2 alone does not show that the new effect is there),
        # the SE x S of the fit at the refit (gap_analysis.birge_factor: the plain SE is too
        # small wherever the fit leaves a misfit).
        n = int(prob.measured_mask().sum())
        dbic = (fit["best"]["G"] - trial["best"]["G"]) * n - math.log(n)
        phi_new, se_new = trial["best"]["magnitudes"][new[0]], v["magnitude_se_scaled"][new[0]]
        stages.append({"named": named + new[:1], "G": trial["best"]["G"],
                       "magnitudes": trial["best"]["magnitudes"], "delta_bic_full": dbic,
                       "magnitude_over_se": abs(phi_new) / se_new if se_new else None,
                       "kept": dbic >= ga.Rules().strong_bic and abs(phi_new) >= 2 * se_new})
        if not stages[-1]["kept"]:
            break
        named.append(new[0])
        fit = trial
    return named, fit, stages


def held_calibrated(prob):
    """The problem with the parameters held at their calibration (J = 0): fits and refits
    then move the named effects alone. Retuning all parameters with the effect can bend them
    towards what a fold's training rows show and its held-out rows do not; the effect alone
    tells whether the effect itself predicts."""
    return dataclasses.replace(prob, J=np.zeros_like(prob.J))


def preferred(prob, joint, alone):
    """Of the two refine() results of the same named effects, retuned with them (`joint`)
    and them alone, the one the data prefer (gap_analysis.preferred_refit, over the measured
    rows): its name, magnitudes and G, and the BIC difference."""
    n = int(prob.measured_mask().sum())
    choice = ga.preferred_refit(n, joint["best"]["G"], alone["best"]["G"], len(prob.param_names))
    best = (alone if choice["refit"] == "alone" else joint)["best"]
    return dict(choice, G=best["G"], magnitudes=best["magnitudes"], n=n)


def full_check(ev, sig, prob, named, iterations=2, tuning=True, effect_fit=None):
    """The recalibrated models simulated: with the named effects (`effect_fit` when the
    staged naming has refitted them already), with them alone (parameters as calibrated)
    and (if `tuning`) without any; G of each against the baseline's."""
    out = {"G_baseline": gap_of(prob, sig["y0"])}
    if tuning:
        out["tuning"] = refine(ev, sig, prob, [], iterations)
    if named:
        out["effect"] = effect_fit or refine(ev, sig, prob, list(named), iterations)
        out["alone"] = refine(ev, sig, held_calibrated(prob), list(named), iterations)
        out["preferred"] = preferred(prob, out["effect"], out["alone"])
    return out


def fold_branches(sig, prob):
    """For diagnose(fold_signatures=): S with every signed effect's branch chosen on the rows
    marked in `rows` alone (the others treated as unmeasured), starting from the central
    differences as branched() does."""
    base = dataclasses.replace(prob, S=np.asarray(sig["S"], dtype=float))

    def on(rows):
        masked = dataclasses.replace(base, y_meas=np.where(rows, base.y_meas, np.nan))
        return branched(sig, masked)[0].S
    return on


def training_problem(sig, prob, rows):
    """A fold's training rows with every signed effect's branch chosen again on them alone
    (the branch chosen on all rows would let the held-out rows pick it)."""
    return dataclasses.replace(prob, S=fold_branches(sig, prob)(rows)).subset(rows)


def heldout_folds(ev, sig, prob, named):
    """Leave one node out and leave one test out with full simulations: refit (linear) on the
    other rows, simulate that model, score the held-out rows."""
    keys = sig["keys"]
    folds = [("node", n) for n in sorted({k["node"] for k in keys})] + \
            [("test", t) for t in sorted({k["test"] for k in keys})]
    rows, models, scored = [], [], []  # scored: (row, label, held rows, index in models)
    for field, value in folds:
        held = np.array([k[field] == value for k in keys])
        train = training_problem(sig, prob, ~held)
        if train.measured_mask().sum() == 0 or (held & prob.measured_mask()).sum() == 0:
            continue
        row = {"fold": f"{field} {value}", "G_baseline": gap_of(prob, sig["y0"], held)}
        for label, eff in (("tuning", []), ("effect", list(named)), ("alone", list(named))):
            if label != "tuning" and not eff:
                continue
            fold = held_calibrated(train) if label == "alone" else train
            point = clipped(ga.linear_fit(fold, eff), sig["effect_names"])
            scored.append((row, label, held, len(models)))
            models.append(fitted_model(sig, point, eff))
        rows.append(row)
    # One batch: every fold's models side by side (they do not depend on each other).
    ys = ev(models) if models else []
    for row, label, held, j in scored:
        row[f"G_{label}"] = gap_of(prob, kept(sig, ys[j]), held)
    pooled = {}
    for label in ("baseline", "tuning", "effect", "alone"):
        vals = [r[f"G_{label}"] for r in rows if f"G_{label}" in r]
        if vals:
            pooled[label] = sum(vals) / len(vals)
    return {"folds": rows, "mean_G": pooled}


# ---------------------------------------------------------------------------------------------
# The paper's data


def crusher_section(t_measured=1.14):
    """The crusher's feed-to-discharge time against the model: never fitted, only checked.
    Signatures from runs/crusher/results/sensitivity (each input x0.8 and x1.2)."""
    res = os.path.join(HERE, "..", "crusher", "results")
    with open(os.path.join(res, "full_run", "summary.json")) as f:
        planes = json.load(f)["planes"]
    t_model = planes["outlet"]["first_time"] - planes["inlet"]["first_time"]
    with open(os.path.join(res, "sensitivity", "sensitivity.json")) as f:
        sens = json.load(f)["rows"]
    t_paper = 1.04  # s, the paper's EDEM simulation (its test: 1.14 s, the default)
    base = next(r for r in sens if r["case"] == "baseline")
    # The chute transit (0.29 m at the feed speed) is rigid: t = L / v + t_crush.
    chute = base["chute_transit"]
    t_crush = t_model - chute
    v_needed = chute / (t_measured - t_crush)
    lines = ["## The crusher (never used for fitting)", "",
             f"Model (runs/crusher/results/full_run): feed-to-discharge {t_model:.3f} s; measured "
             f"{t_measured} s; the paper's EDEM {t_paper} s. Gap {100 * (t_model / t_measured - 1):+.1f} %.",
             "", "| input | x0.8 | x1.2 | can it close a gap of "
             f"{t_measured - t_model:+.2f} s? |", "|---|---|---|---|"]
    by = {}
    for r in sens:
        if r["case"] != "baseline":
            by.setdefault(r["input"], {})[r["factor"]] = r["change_percent"]
    need = 100 * (t_measured / base["feed_to_discharge"] - 1)
    for name, ch in by.items():
        best = max(abs(v) for v in ch.values())
        if name == "feed_speed":
            verdict = (f"yes: the chute transit is L / v, and v = {v_needed:.2f} m/s "
                       f"(x{v_needed:.2f}) gives {t_measured} s")
        else:
            verdict = f"no: {best:.1f} % at most, of the {need:+.0f} % needed"
        lines.append(f"| {name} | {ch.get(0.8, float('nan')):+.1f} % | "
                     f"{ch.get(1.2, float('nan')):+.1f} % | {verdict} |")
    drag_path = os.path.join(res, "sensitivity", "air_drag_cd1.json")
    drag = None
    if os.path.exists(drag_path):
        with open(drag_path) as f:
            drag = json.load(f)
        lines.append(f"| air_drag (C_d 0 to 1) | | {drag['change_percent']:+.1f} % | no: "
                     f"{drag['change_percent']:.1f} % at C_d 1, of the {need:+.0f} % needed |")
        by["air_drag_cd1"] = {1.0: drag["change_percent"]}
    lines += ["", f"Only the feed speed moves the time by more than the first-passage scatter. "
              f"The time is a rigid chute transit ({chute:.2f} s at the assumed 1 m/s) plus "
              f"{t_crush:.3f} s from the mouth to the first discharge; no bond, contact or air "
              f"effect acts on the transit. A feed speed of {v_needed:.2f} m/s (feed_speed "
              f"magnitude {v_needed - 1:+.2f}) would give the measured {t_measured} s. The paper gives "
              "no feed speed: measuring it (video of the intake) is the experiment that "
              "decides the crusher comparison.", ""]
    return "\n".join(lines), {"t_model": t_model, "t_measured": t_measured,
                              "chute_transit": chute, "mouth_to_discharge": t_crush,
                              "feed_speed_needed": v_needed, "sensitivity_percent": by}


def measurements(args, scope):
    """The measured data: a Table 2 format CSV (default the paper's) and optional curves."""
    y, se, _ = study.table2_measurements(scope, args.data)
    if args.curves:
        y, se = study.add_curves(scope, y, se, args.curves)
    return y, se


def run_paper(args, scope, ev):
    y, se = args.measured  # (read and checked by main(), before any simulation)
    sig = signatures(ev, scope, args.out)
    prob, branches = branched(sig, problem(sig, kept(sig, y), kept(sig, se)))
    d = ga.diagnose(prob, fold_signatures=fold_branches(sig, prob))
    d["branches"] = branches
    scatter = scatter_check(sig, d, kept(sig, y), replicate_scatter(scope, sig, args.data))
    if scatter:
        d["scatter_check"] = scatter
    named, fit, stages = staged_naming(ev, sig, prob, d, max(0, args.refine))
    d["staged_naming"] = {"named": named, "stages": stages}
    check = full_check(ev, sig, prob, named, iterations=max(0, args.refine), effect_fit=fit)
    folds = heldout_folds(ev, sig, prob, named)
    crusher_md, crusher = crusher_section(args.crusher_time)
    d["full_simulation"] = {k: v for k, v in check.items()}
    d["heldout_full_simulation"] = folds
    d["crusher"] = crusher
    d["simulations"] = ev.simulations
    extra = "\n".join([scatter_md(scatter, sig["keys"]), staged_md(named, stages),
                       full_md(check), folds_md(folds), crusher_md])
    if ev.root:
        source = os.path.basename(args.data) if args.data else "the paper's Table 2"
        title = f"Gap diagnosis: {source}"
        ga.write_report(d, args.out, title, extra_md=extra)
        print(json.dumps(d["verdict"], indent=1))
    return 0


def full_md(check):
    lines = ["## How far, with full simulations", "",
             "Recalibrated by a linear fit and Gauss-Newton steps, each point simulated; the "
             "best simulated point's G = chi2/n over all measured rows (noise floor 1).", "",
             "| model | G | effect magnitudes | G per iteration |", "|---|---|---|---|",
             f"| baseline (calibrated) | {check['G_baseline']:.3g} | - | - |"]
    for label, text in (("tuning", "recalibrated, tuning"),
                        ("effect", "recalibrated, tuning + effect"),
                        ("alone", "effect alone (parameters as calibrated)")):
        if label in check:
            b = check[label]["best"]
            mags = ", ".join(f"{k} {v:+.3g}" for k, v in b["magnitudes"].items()) or "-"
            its = " / ".join(f"{h['G']:.3g}" for h in check[label]["history"])
            lines.append(f"| {text} | {b['G']:.3g} | {mags} | {its} |")
    if "preferred" in check:
        lines += ["", preferred_sentence(check["preferred"])]
    return "\n".join(lines + [""])


def preferred_sentence(p):
    """The refit the data prefer, in words (gap_analysis.preferred_refit)."""
    which = ("the effect alone (parameters as calibrated)" if p["refit"] == "alone"
             else "the recalibration with tuning + effect")
    mags = ", ".join(f"{k} {v:+.3g}" for k, v in p["magnitudes"].items())
    return (f"The data prefer {which}: {mags}, G {p['G']:.3g} (BIC of tuning + effect minus "
            f"that of the effect alone over the {p['n']} measured rows: {p['delta_bic']:+.1f}; "
            "the retuning must lower chi2 by ln n per parameter to pay for itself).")


def staged_md(named, stages):
    lines = ["## Naming with full simulations", "",
             "Each named effect is refitted with full simulations before the next is sought "
             "at the refit (a further effect must explain what is left there).", ""]
    if not stages:
        return "\n".join(lines + ["No effect was named at the first stage.", ""])
    lines += ["| stage | effects | G at the refit | magnitudes | Delta BIC (full sims) | next |",
              "|---|---|---|---|---|---|"]
    for i, st in enumerate(stages, 1):
        nxt = st.get("next", {})
        kept = "-" if "kept" not in st else (f"{st['delta_bic_full']:.1f} "
                                             f"({'kept' if st['kept'] else 'rejected'})")
        lines.append(f"| {i} | {', '.join(st['named'])} | {st['G']:.3g} | " +
                     ", ".join(f"{k} {v:+.3g}" for k, v in st["magnitudes"].items()) +
                     f" | {kept} | {nxt.get('status', '-')}: "
                     f"{', '.join(nxt.get('named', [])) or '-'} |")
    return "\n".join(lines + ["", f"Named: **{', '.join(named)}**.", ""])


def folds_md(folds):
    lines = ["## Held-out folds, with full simulations", "",
             "Each fold's model is refitted (linear) without the fold's rows, simulated, and "
             "scored on the held-out rows (G = chi2/n there; noise floor 1).", "",
             "| fold | baseline | tuning only | tuning + effect | effect alone (parameters as "
             "calibrated) |", "|---|---|---|---|---|"]
    f = lambda r, k: f"{r[k]:.3g}" if k in r else "-"
    for r in folds["folds"]:
        lines.append(f"| {r['fold']} | {f(r, 'G_baseline')} | {f(r, 'G_tuning')} | "
                     f"{f(r, 'G_effect')} | {f(r, 'G_alone')} |")
    m = folds["mean_G"]
    lines.append(f"| mean | {f(m, 'baseline')} | {f(m, 'tuning')} | {f(m, 'effect')} | "
                 f"{f(m, 'alone')} |")
    return "\n".join(lines + [""])


# ---------------------------------------------------------------------------------------------
# Blind tests


def blind_truths(scope, per_effect, seed):
    """Synthetic realities: each effect at `per_effect` random magnitudes (|phi| uniform in
    0.35-1 of its plausible range, the literature's sign or a random one), two with no effect
    (fresh noise seeds), and pairs of effects."""
    rng = random.Random(seed)
    truths = []
    for name in scope.effects:
        e = effects.CATALOGUE[name]
        for _ in range(per_effect):
            sign = e.sign or rng.choice((-1, 1))
            truths.append({name: sign * e.plausible * rng.uniform(0.35, 1.0)})
    truths += [{}, {}]
    names = list(scope.effects)
    for pair in list(zip(names[0::2], names[1::2]))[:2]:
        truths.append({n: (effects.CATALOGUE[n].sign or 1) * 0.8 * effects.CATALOGUE[n].plausible
                       for n in pair})
    return truths


# A twin's scatter realisations (Scope.realisations > 1) are seeds TWIN_REALISATIONS_FROM + 1
# on, none of the model's 1..K: no stalk on the bench is one of the model's realisations.
TWIN_REALISATIONS_FROM = 10


def twin_realisations_from(scope):
    return TWIN_REALISATIONS_FROM if scope.realisations > 1 else 0


def truth_models(truths, scope):
    noise_seed = 100
    models = []
    for t in truths:
        if t:
            models.append(study.model(effect_magnitudes=t,
                                      realisations_from=twin_realisations_from(scope)))
        else:
            noise_seed += 1
            models.append(study.model(noise_seed=noise_seed))
    return models


# The truth re-simulated with every magnitude x (1 + ORACLE_REL): the same physics to 1e-4
# (decks write a magnitude to 6 significant digits, so the change survives), a new
# realisation of the simulation's own chaos (a fracture path switches under a change in the
# last bits). Its G against the twin is the floor any refit can reach on that twin.
ORACLE_REL = 1e-4


def oracle_models(truths, realisations_from=0):
    """Per twin, its truth with every magnitude x (1 + ORACLE_REL) (a scatter on the twin's
    realisations); None for a twin without a hidden effect (its truth is a baseline under a
    noise seed: nothing to scale)."""
    return [study.model(effect_magnitudes={k: v * (1.0 + ORACLE_REL) for k, v in t.items()},
                        realisations_from=realisations_from)
            if t else None for t in truths]


def truth_runs(ev, sig, scope, truths, oracle):
    """The twins' truths simulated, and (if `oracle`) their oracles in the same batch:
    (y per twin, y of its oracle or None per twin)."""
    oracles = oracle_models(truths, twin_realisations_from(scope)) if oracle \
        else [None] * len(truths)
    extra = [m for m in oracles if m is not None]
    ys = [kept(sig, y) for y in ev(truth_models(truths, scope) + extra)]
    rest = iter(ys[len(truths):])
    return ys[:len(truths)], [None if m is None else next(rest) for m in oracles]


def truth_spreads(ev, sig, scope, truths):
    """Per twin, the SD between the realisations its truth is the mean of (a scatter with
    Scope.realisations > 1), kept rows; None for the others."""
    spread = getattr(ev, "spread", {})
    ids = [study.model_id(m) for m in truth_models(truths, scope)]
    return [kept(sig, spread[i]) if i in spread else None for i in ids]


def synthetic_measurement(y_true, rse, rng, spread=None, realisations=1):
    """The twin's 'test bench': the truth plus Gaussian noise at Table 2's replicate scatter
    (standard error of a 3-replicate mean), and that standard error as its sigma. A truth
    that is a mean over realisations of a scatter (`spread`: their SD) also carries that
    mean's own standard error, SD / sqrt(K), as a measured mean carries its replicates'."""
    bench = [r * abs(v) for r, v in zip(rse, y_true)]
    y = [v + rng.gauss(0.0, s) for v, s in zip(y_true, bench)]
    if spread is None:
        return y, bench
    return y, [math.hypot(s, d / math.sqrt(realisations)) for s, d in zip(bench, spread)]


def linear_diagnosis(sig, y_meas, se):
    """The linear stage on one set of measurements: the problem with its branches chosen,
    the branches, and gap_analysis.diagnose() with each fold choosing its own."""
    prob, branches = branched(sig, problem(sig, y_meas, se))
    return prob, branches, ga.diagnose(prob, fold_signatures=fold_branches(sig, prob))


def blind_case(ev, sig, truth, y_true, measured, check_full, y_oracle=None):
    y_meas, se = measured
    prob, branches, d = linear_diagnosis(sig, y_meas, se)
    named = d["verdict"]["named"]
    # Visible: the effect moves some observable by more than twice the replicate SD.
    rep_sd = [s * math.sqrt(3) for s in se]
    # (a twin's observable at 0, e.g. no post-peak drop, has no relative scatter: left out)
    shift = max((abs(a - b) / s for a, b, s in zip(y_true, sig["y0"], rep_sd) if s > 0),
                default=0.0)
    case = {"true": sorted(truth), "true_magnitude": truth, "named": named,
            "status": d["verdict"]["status"], "reason": d["verdict"]["reason"],
            "recovered_linear": d["verdict"].get("magnitudes") or {},
            "recovered_linear_se": d["verdict"].get("magnitude_se") or {},
            "recovered_linear_se_scaled": d["verdict"].get("magnitude_se_scaled") or {},
            "se_scale_factor": d["verdict"].get("se_scale_factor"),
            "max_shift_in_replicate_sd": shift, "visible": shift > 2.0,
            "heldout_shrinkage": d["how_far"].get("heldout_shrinkage") if named else None,
            "G_heldout_linear": d["how_far"].get("pooled_heldout"),
            "effects_table": d["which"].get("effects"), "branches": branches,
            "y_true": y_true, "y_meas": y_meas}
    # Visible after tuning: the part of the hidden effect(s)' simulated response y_true - y0
    # that no retuning absorbs exceeds twice the replicate SD (whitened, the norm over all
    # observables). Judged on the response itself, not on the naming signature: that one's
    # branch is chosen by the noisy data and can be the other side's secant.
    case["retuned_shift"] = ga.retuned_norm(prob, np.asarray(y_true) - np.asarray(sig["y0"]))
    case["visible_after_tuning"] = bool(truth) and case["retuned_shift"] > 2.0 * math.sqrt(3)
    case["recovered"] = dict(case["recovered_linear"])
    if y_oracle is not None:
        case["G_oracle"], case["y_oracle"] = gap_of(prob, y_oracle), list(y_oracle)
        case["oracle_linear"] = oracle_verdict(sig, y_true, measured, y_oracle)
    if not truth:
        case["visible"] = False  # nothing hidden: the shift is the simulation's own noise
    if named and check_full >= 0:
        case["named_linear"] = named
        final, fit, stages = staged_naming(ev, sig, prob, d, check_full)
        case["named"], case["stages"] = final, stages
        # The staged naming may keep fewer effects than the linear verdict named.
        case["status"] = "effect named" if len(final) == 1 else "effects named"
        case["recovered"] = fit["best"]["magnitudes"]
        case["G_full"] = {"baseline": gap_of(prob, sig["y0"]), "effect": fit["best"]["G"],
                          "iterations": [h["G"] for h in fit["history"]]}
        alone = refine(ev, sig, held_calibrated(prob), final, check_full)
        case["alone"] = {"G": alone["best"]["G"], "magnitudes": alone["best"]["magnitudes"],
                         "iterations": [h["G"] for h in alone["history"]]}
        case["preferred"] = preferred(prob, fit, alone)
    return case


def oracle_verdict(sig, y_true, measured, y_oracle):
    """The linear verdict on the oracle's twin: the same measurement noise on the re-simulated
    truth. Where it names other effects or magnitudes than the twin's own verdict, the
    simulation's chaos alone decides the answer (no simulation: the linear stage only)."""
    y_meas, se = measured
    twin = [o + (m - t) for o, m, t in zip(y_oracle, y_meas, y_true)]
    v = linear_diagnosis(sig, twin, se)[2]["verdict"]
    return {"status": v["status"], "named": v["named"], "magnitudes": v.get("magnitudes") or {}}


def blind_cases(ev, sig, truths, y_truths, measured, args, y_oracles=None):
    """blind_case() of every twin, in the twins' order. Without MPI all twins run side by
    side (each twin's refits are a chain of single models, which alone would leave --jobs
    slots idle at the end of every model); a twin depends only on its own data, so the
    results are those of one twin after another. Under MPI every rank must make the same
    collective calls in the same order: one twin at a time."""
    workers = 1 if ev.comm else max(1, len(truths))
    done, lock = {}, threading.Lock()

    def one(i):
        case = blind_case(ev, sig, truths[i], y_truths[i], measured[i], args.refine,
                          y_oracles[i] if y_oracles else None)
        with lock:
            done[i] = case
            write_file(ev, os.path.join(args.out, "blind_cases.jsonl"), "".join(
                json.dumps(done[k], default=float) + "\n" for k in sorted(done)))
        ev.log(f"blind: true {truths[i] or 'none'} -> {case['status']}: {case['named']} "
               f"{case['recovered']}")

    with cf.ThreadPoolExecutor(max_workers=workers) as pool:
        for fut in [pool.submit(one, i) for i in range(len(truths))]:
            fut.result()
    return [done[i] for i in range(len(truths))]


def run_blind(args, scope, ev):
    sig = signatures(ev, scope, args.out)
    truths = blind_truths(scope, args.per_effect, args.seed)
    y_truths, y_oracles = truth_runs(ev, sig, scope, truths, args.oracle)
    rse = kept(sig, study.relative_standard_error(scope))
    rng = random.Random(args.seed + 1)
    spreads = truth_spreads(ev, sig, scope, truths)
    measured = [synthetic_measurement(y_true, rse, rng, d, scope.realisations)
                for y_true, d in zip(y_truths, spreads)]
    cases_out = blind_cases(ev, sig, truths, y_truths, measured, args, y_oracles)
    visible = visible_cases(cases_out)
    cm = ga.confusion_matrix(cases_out, scope.effects)
    cm_visible = ga.confusion_matrix(visible, scope.effects)
    summary = {"confusion_all": cm, "confusion_visible": cm_visible,
               "simulations": ev.simulations, "signature_noise": sig["sim_noise_relative"],
               "interval_coverage": ga.interval_coverage(cases_out), "cases": len(cases_out),
               "magnitude_within_25pct": magnitude_counts(visible)}
    if not ev.root:
        return 0
    write_file(ev, os.path.join(args.out, "blind_summary.json"),
               json.dumps(summary, indent=1, default=float))
    ga.plot_confusion(cm_visible, os.path.join(args.out, "confusion.png"))
    text = blind_md(cases_out, cm, cm_visible, sig, summary["magnitude_within_25pct"])
    write_file(ev, os.path.join(args.out, "blind_report.md"), text)
    print(text)
    return 0


def blind_md(cases_out, cm, cmv, sig, magnitudes):
    """The blind report; ``magnitudes``: magnitude_counts() of the counted cases."""
    oracle = any("G_oracle" in c for c in cases_out)
    lines = ["# Blind tests of the gap diagnosis (synthetic twins)", "",
             "Each twin: the calibrated model with hidden effect(s) at a random magnitude, plus "
             "Gaussian noise at Table 2's replicate scatter; the diagnosis starts from the "
             "baseline without knowing it. 'Visible': the effect moves some observable by more "
             "than twice the replicate SD; 'after tuning': so does the part of it that no "
             "retuning of the calibrated parameters absorbs (the confusion matrix counts "
             "these and the no-effect cases).", "",
             "| true | magnitude | visible / after tuning | status | named | "
             "recovered (linear verdict) | "
             "preferred refit | full-sim G (baseline / each recalibration) |"
             + (" oracle G |" if oracle else ""),
             "|---|---|---|---|---|---|---|---|" + ("---|" if oracle else "")]
    g = lambda c: f"{c['G_full']['baseline']:.3g} / " + " / ".join(
        f"{x:.3g}" for x in c["G_full"]["iterations"]) if "G_full" in c else "-"
    for c in cases_out:
        mags = ", ".join(f"{k} {v:+.3g}" for k, v in c["true_magnitude"].items()) or "-"
        rec = ", ".join(f"{k} {v:+.3g}" for k, v in c["recovered_linear"].items()) or "-"
        pref = c.get("preferred")
        pref = "-" if pref is None else f"{pref['refit']}: " + ", ".join(
            f"{k} {v:+.3g}" for k, v in pref["magnitudes"].items())
        lines.append(f"| {'+'.join(c['true']) or 'none'} | {mags} | "
                     f"{'yes' if c['visible'] else 'no'} / "
                     f"{'yes' if c['visible_after_tuning'] else 'no'} | {c['status']} | "
                     f"{', '.join(c['named']) or '-'} | {rec} | {pref} | {g(c)} |"
                     + (f" {c['G_oracle']:.3g} |" if "G_oracle" in c else " - |" if oracle else ""))
    lines += ["", "## Confusion matrix (cases visible after tuning, and no-effect cases)", "",
              "| true \\ named | " + " | ".join(cmv["columns"]) + " |",
              "|---" * (len(cmv["columns"]) + 1) + "|"]
    for row, counts in zip(cmv["rows"], cmv["counts"]):
        lines.append(f"| {row} | " + " | ".join(str(x) for x in counts) + " |")
    pct = lambda x: "n/a" if x is None else f"{100 * x:.0f} %"
    shrink = cmv["heldout_shrinkage_median"]
    g_full = [c["G_full"] for c in cases_out if "G_full" in c]
    noise = ", ".join(f"{k} {100 * v:.1f} %" for k, v in sig["sim_noise_relative"].items())
    lines += ["",
              f"- right effect named first: {pct(cmv['accuracy_first'])} of the cases visible "
              f"after tuning and the no-effect cases ({pct(cm['accuracy_first'])} of all "
              f"{cm['n_cases']})",
              f"- exactly the hidden effects named: {pct(cmv['all_named_correct'])}",
              "- magnitude within 25 % (the linear verdict's, of record): "
              + ", ".join(f"{pct(v)}" if k == "linear" else f"{k} {pct(v)}"
                          for k, v in magnitudes.items()),
              "- held-out shrinkage (linear cross-validation, median): "
              + ("n/a" if shrink is None else f"{shrink:.2f}")]
    med = lambda v: float(np.median(v))
    held = [c["G_heldout_linear"] for c in cases_out
            if c["named"] and (c.get("G_heldout_linear") or {}).get("G_alone") is not None]
    if held:
        m = {k: med([h["G_" + k] for h in held]) for k in ("baseline", "tuning", "effect", "alone")}
        lines.append(f"- held-out G (linear cross-validation pooled over the folds, median of "
                     f"{len(held)} named cases): baseline {m['baseline']:.3g}, tuning "
                     f"{m['tuning']:.3g}, tuning + the named effects {m['effect']:.3g}, the "
                     f"named effects alone (parameters as calibrated) {m['alone']:.3g} (noise "
                     "floor 1)")
    if g_full:
        lines.append(f"- full-simulation G over all observables (median of {len(g_full)} named "
                     f"cases): baseline {med([g['baseline'] for g in g_full]):.3g}, after the "
                     f"refit {med([g['effect'] for g in g_full]):.3g} (noise floor 1)")
    alone = [c for c in cases_out if "alone" in c]
    if alone:
        within = magnitude_counts(alone)["effects alone"]
        lines.append(f"- the named effects alone, refitted with full simulations and the "
                     f"parameters as calibrated (median of {len(alone)}): G "
                     f"{med([c['alone']['G'] for c in alone]):.3g}; magnitudes within 25 %: "
                     f"{pct(within)} of these cases' hidden effects")
    lines += preferred_lines(cases_out, med, pct)
    lines += coverage_lines(cases_out)
    lines += oracle_lines(cases_out, med)
    lines += [f"- simulation noise (relative SD per test:feature): {noise}", ""]
    return "\n".join(lines)


def visible_cases(cases_out):
    """The cases the confusion matrix counts: visible after tuning, and the no-effect ones."""
    return [c for c in cases_out if c["visible_after_tuning"] or not c["true"]]


def magnitude_counts(cases):
    """Fraction of the hidden effects within 25 % by each estimate the cases carry: the
    linear verdict (the verdict's magnitude), and with full-simulation refits the tuning +
    effects refit, the effects alone and the refit the data prefer."""
    gets = {"linear": lambda c: c["recovered_linear"]}
    if any("alone" in c for c in cases):  # blind_case sets the three refits together
        gets.update({"tuning + effects refit": lambda c: c["recovered"],
                     "effects alone": lambda c: c.get("alone", {}).get("magnitudes", {}),
                     "preferred refit": lambda c: c.get("preferred", {}).get("magnitudes", {})})
    return {k: within_25pct(cases, g) for k, g in gets.items()}


def within_25pct(cases, magnitudes):
    """Fraction of the cases' hidden effects that `magnitudes(case)` recovers within 25 %
    (gap_analysis.confusion_matrix's count, for another estimate than "recovered")."""
    return ga.confusion_matrix([dict(c, recovered=magnitudes(c)) for c in cases])[
        "magnitude_within_25pct"]


def preferred_lines(cases_out, med, pct):
    """The refit the data prefer per case (gap.preferred), against the two it chose from and
    the linear stage, over the same cases: how often each recovers the hidden magnitudes
    within 25 %."""
    pref = [c for c in cases_out if "preferred" in c]
    if not pref:
        return []
    within = {k: pct(v) for k, v in magnitude_counts(pref).items()}
    n_alone = sum(1 for c in pref if c["preferred"]["refit"] == "alone")
    return [f"- the refit the data prefer (BIC, tuning + effects against the effects alone; "
            f"median of {len(pref)}): the effects alone in {n_alone} of {len(pref)}, G "
            f"{med([c['preferred']['G'] for c in pref]):.3g}; magnitudes within 25 %: "
            f"{within['preferred refit']} of these cases' hidden effects (tuning + effects "
            f"{within['tuning + effects refit']}, effects alone {within['effects alone']}, "
            f"the linear stage {within['linear']})"]


def coverage_lines(cases_out):
    """How often the linear magnitudes' 95 % intervals hold the truth, plain and x S."""
    cov = ga.interval_coverage(cases_out)
    if not cov["n"]:
        return []
    return [f"- the linear verdict's 95 % intervals hold the true magnitude for "
            f"{cov['held_plain']} of {cov['n']} named hidden effects (RMS z "
            f"{cov['rms_z_plain']:.2g}); widened by S = sqrt(chi2/dof) after the fit (Birge "
            f"1932): {cov['held_scaled']} of {cov['n']} (RMS z {cov['rms_z_scaled']:.2g})"]


def oracle_lines(cases_out, med):
    """The refits against the oracle floor (the truth re-simulated), over the named twins
    that have one, and the oracle's twins' verdicts; nothing without --oracle."""
    both = [c for c in cases_out if "G_oracle" in c and "G_full" in c]
    if not both:
        return []
    within = lambda g: sum(1 for c in both if g(c) <= 2.0 * c["G_oracle"])
    has_alone = any("alone" in c for c in both)
    line = (f"- oracle floor (each twin's truth re-simulated, magnitudes x (1 + {ORACLE_REL:g}); "
            f"median of {len(both)} named cases): G {med([c['G_oracle'] for c in both]):.3g}, "
            f"against {med([c['G_full']['effect'] for c in both]):.3g} after the refit")
    if has_alone:
        line += f" and {med([c['alone']['G'] for c in both if 'alone' in c]):.3g} with the " \
                "effects alone"
    line += f"; refits within twice their twin's floor: {within(lambda c: c['G_full']['effect'])}" \
            f" of {len(both)}"
    if has_alone:
        alone = within(lambda c: c["alone"]["G"] if "alone" in c else math.inf)
        line += f" (effects alone: {alone})"
    return [line] + oracle_twin_lines(cases_out, med)


def oracle_twin_lines(cases_out, med):
    """How often the oracle's twin gets the twin's own linear verdict, and how far apart
    their magnitudes are where it does."""
    twins = [c for c in cases_out if "oracle_linear" in c]
    if not twins:
        return []
    same = [c for c in twins if c["oracle_linear"]["named"] ==
            (c["named_linear"] if "named_linear" in c else c["named"])]
    moved = [abs(c["oracle_linear"]["magnitudes"][n] / v - 1.0) for c in same
             for n, v in c["recovered_linear"].items() if v]
    return [f"- the oracle's twin (the same noise on the re-simulated truth), linear verdict: "
            f"the same effects named as the twin's in {len(same)} of {len(twins)}; their linear "
            f"magnitudes differ by a median {100 * med(moved) if moved else 0:.0f} % (largest "
            f"{100 * max(moved, default=0):.0f} %)"]


# ---------------------------------------------------------------------------------------------


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("paper", "blind"), help="diagnose Table 2, or blind tests")
    ap.add_argument("--out", required=True, help="study folder (reruns resume)")
    ap.add_argument("--runs-dir", help="simulation folders (default OUT/runs); share one "
                    "between studies to reuse the signature runs")
    ap.add_argument("--jobs", type=cli_args.at_least(1), default=2,
                    help="simulations side by side per process")
    ap.add_argument("--small", action="store_true",
                    help="the ctest campaign: impact and compression at nodes 2 and 6, three "
                    "parameters, effects rate and moisture")
    ap.add_argument("--per-effect", type=cli_args.at_least(1), default=2,
                    help="blind twins per effect")
    ap.add_argument("--seed", type=int, default=1, help="blind magnitudes and noise")
    ap.add_argument("--refine", type=cli_args.at_least(-1), default=1,
                    help="Gauss-Newton steps with full simulations after the linear fit "
                    "(blind: 0 = simulate the linear fit only, -1 = no full simulation)")
    ap.add_argument("--data", help="paper: measured values in the format of "
                    "runs/paper/data/table2_results.csv (default: the paper's Table 2)")
    ap.add_argument("--curves", help="paper: folder of measured force-displacement curves, "
                    "<bending|compression>_node<N>[_r<k>].csv (displacement_m, force_N)")
    ap.add_argument("--crusher-time", type=cli_args.above(0.0), default=1.14,
                    help="paper: measured feed-to-discharge time, s (default 1.14, the paper's)")
    ap.add_argument("--effects", help="comma-separated effects to consider (default: all of "
                    f"{','.join(effects.CATALOGUE)})")
    ap.add_argument("--params", default=study.CALIBRATED,
                    help="baseline parameters (JSON with a 'parameters' table; default the "
                    "calibrated set runs/paper/calibrated_parameters.json)")
    ap.add_argument("--stalkdem", default=None, help="stalkdem executable")
    ap.add_argument("--oracle", action="store_true",
                    help="blind: also simulate each twin's truth with its magnitudes x (1 + "
                    f"{ORACLE_REL:g}), whose G is the floor a refit can reach (one model per "
                    "twin more)")
    ap.add_argument("--far-chords", action=argparse.BooleanOptionalAction, default=True,
                    help="also simulate each effect at +-its plausible magnitude (one model "
                    "per effect and sign more) and let the naming take the chord to it "
                    "(default; --no-far-chords: the secants to +-step only, as before "
                    "2026-12-16)")
    ap.add_argument("--realisations", type=cli_args.at_least(1), default=1,
                    help="a model with a scatter (weibull) is the mean over this many "
                    "realisations of its random field, seeds 1..K (a blind twin's: 11..10+K, "
                    "its own stalks); its SD between them joins the noise. Default 1: one "
                    "realisation, seed 1, shared with the twins")
    a = ap.parse_args(argv)
    if a.realisations > TWIN_REALISATIONS_FROM:
        ap.error(f"--realisations: at most {TWIN_REALISATIONS_FROM} (the twins' realisations "
                 f"start at seed {TWIN_REALISATIONS_FROM + 1}), got {a.realisations}")
    scope = SMALL if a.small else study.Scope()
    scope = dataclasses.replace(scope, realisations=a.realisations)
    if a.far_chords:
        scope = dataclasses.replace(scope, far_chords=True)
    if a.effects:
        chosen = tuple(e.strip() for e in a.effects.split(",") if e.strip())
        unknown = [e for e in chosen if e not in effects.CATALOGUE]
        if unknown:
            ap.error(f"--effects: unknown {', '.join(unknown)}; expected among "
                     f"{', '.join(effects.CATALOGUE)}")
        if not chosen:
            ap.error(f"--effects: no effect named; expected among {', '.join(effects.CATALOGUE)}")
        scope = dataclasses.replace(scope, effects=chosen)
    for path, what in ((a.data, "--data"), (a.curves, "--curves"), (a.params, "--params")):
        if path and not os.path.exists(path):
            ap.error(f"{what}: {path} does not exist")
    if a.what == "paper":
        try:
            a.measured = measurements(a, scope)
        except (OSError, ValueError) as exc:
            ap.error(f"measured data: {exc}")
    try:
        base = study.baseline_parameters(a.params)
    except (OSError, ValueError) as exc:
        ap.error(f"--params: {exc}")
    os.makedirs(a.out, exist_ok=True)
    ev = study.Evaluator(scope, a.runs_dir or os.path.join(a.out, "runs"), a.jobs, a.stalkdem,
                         base=base)
    t0 = time.time()
    rc = (run_paper if a.what == "paper" else run_blind)(a, scope, ev)
    ev.log(f"{ev.simulations} new simulations, {time.time() - t0:.0f} s")
    return rc


if __name__ == "__main__":
    sys.exit(main())
