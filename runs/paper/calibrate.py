#!/usr/bin/python3
"""Automatic calibration of the stalk's bond parameters against the paper's Table 2.

With the measured critical stresses fixed (Table 1, as in the paper), it calibrates the bond
normal stiffness per unit area and the bonded-disk radius of each material where the data
separate them: lower skin (internodes 1-5), upper skin (6-10) and inner pulp (which carries
most of the compression load and little of the bending), and with --model softening (the
default) each material's bond fracture energy (J/m^2; softening bonds yield at the critical
stress and dissipate up to that energy per bond area, STALK_MODEL.md). --model brittle is the
paper's brittle parallel bond (runs/paper/calibrated_brittle_parameters.json). Shear stiffness
stays one tenth of the normal stiffness, the ratio of every row of Table 1. The contact radii stay the paper's
4 mm / 6 mm: with these stiffnesses bonds break by stress long before the 6 mm separation
limit, so the contact radius has no effect on the fracture (STALK_MODEL.md).

Strategy (postproc/calibration.py): a Latin-hypercube design, then rounds of an RBF surrogate's
minimiser plus exploration points, then a Nelder-Mead polish. Every candidate is logged
(JSON Lines) and a rerun with the same --out resumes without rerunning finished candidates or
finished cases. The cases of a batch run side by side: --jobs at a time per process, and under
`mpiexec -n N` on N ranks (mpi4py; case i of a batch on rank i mod N).

    /usr/bin/python3 runs/paper/calibrate.py --out out/calibration
    mpiexec -n 4 /usr/bin/python3 runs/paper/calibrate.py --out out/calibration --jobs 1
    /usr/bin/python3 runs/paper/calibrate.py --nodes 2 6 --out out/holdout \
        --runs-dir out/calibration/runs     # hold-out; reuses the shared design's runs

The stalk's Hertz-Mindlin contact moduli are held fixed, not calibrated: by default INPUTS.md's
softened 22 / 20 / 2 MPa (or those of --start); --contact-moduli measured uses the measured
compression moduli instead, and the result carries them (E_lower, E_upper, E_pulp), so every
deck made from it uses them (cases.CONTACT_MODULUS_KEYS):

    /usr/bin/python3 runs/paper/calibrate.py --contact-moduli measured \
        --start runs/paper/calibrated_parameters.json --out out/calibration_measured

The objective is the mean over the three tests of the RMS of the paper's Eq. 1 errors over the
Table 2 rows of the chosen nodes (three replicates per node against one simulated specimen per
node, or with --replicates 3 against the mean of three specimens of diameter x 1.00, 0.97 and
1.03: a specimen 5-6 particles across moves by tens of per cent with its size, STALK_MODEL.md,
and one specimen per node lets the search fit that scatter). --press-value first-fracture compares the load at the first fracture of a bending or
compression run instead of the largest load of its travel: a finer stalk (--particle-radius 1)
breaks and is then pressed on into a compact bed whose load at the end of the travel exceeds
the fracture load (contact_moduli/README.md). Such a run ends 0.3 mm of travel after its first
fracture ([stop] first_fracture_drop): the rows up to it are the whole run's, so the value is
too, and the runs take a fraction of the time; their largest load is then not the whole travel's.
"""

import argparse
import concurrent.futures as cf
import dataclasses
import json
import math
import os
import shutil
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))
sys.path.insert(0, HERE)

import calibration  # noqa: E402
import cases  # noqa: E402
import cli_args  # noqa: E402
import runner  # noqa: E402

TEST_COLUMN = {"impact": "impact_energy_test_J", "bending": "bending_force_test_N",
               "compression": "compression_force_test_N"}


SHEAR_RATIO = 0.1  # ks / kn of every row of Table 1


def space(model="softening", free=None):
    """The calibrated dimensions; `free` keeps only the named ones (a block calibration)."""
    dims = [
        ("kn_lower", 1e10, 1e13, True),    # N/m^3; Table 1: 5.5e9
        ("rb_lower", 0.2e-3, 1.2e-3, True),  # m; paper: 1.1 mm
        ("kn_upper", 1e10, 1e13, True),    # Table 1: 4.98e9
        ("rb_upper", 0.2e-3, 1.2e-3, True),
        ("kn_pulp", 1e9, 1e12, True),      # Table 1: 5.05e8
        ("rb_pulp", 0.5e-3, 2.0e-3, True),
    ]
    if model == "softening":
        # J/m^2 per bond area. From below the elastic energy at a skin bond's shear peak
        # (tau_c^2 / 2 k_s, 4e3 J/m^2 at the brittle calibration) to several times its tensile
        # one (sigma_c^2 / 2 k_n, 5e4): from brittle to fully ductile bonds.
        dims += [("gf_lower", 1e3, 5e5, True), ("gf_upper", 1e3, 5e5, True),
                 ("gf_pulp", 1e2, 1e5, True)]
    if free:
        # A skin-pulp pair's own bond values (cases.PAIR_ROWS), only where --free names them:
        # the joint calibration keeps Table 1's rule that skin-pulp bonds are pulp bonds.
        bounds = {d[0]: d[1:] for d in dims}
        dims += [(f"{k}_{row}",) + bounds[f"{k}_{parent}"]
                 for row, parent in cases.PAIR_ROWS.items() for k in ("kn", "rb", "gf")
                 if f"{k}_{row}" in free and f"{k}_{parent}" in bounds]
        unknown = sorted(set(free) - {d[0] for d in dims})
        if unknown:
            raise ValueError(f"--free: no calibrated parameter {unknown} in the {model} model "
                             f"(expected some of {[d[0] for d in dims]}, or a skin-pulp pair's "
                             f"kn / rb / gf, e.g. rb_lower_pulp)")
        dims = [d for d in dims if d[0] in free]
    return calibration.ParameterSpace(dims)


# Percentage points added to a press case's error when its largest load is the force at the end
# of the travel (no fracture peak, runner's peak_at_travel_end): steers the search away from
# stalks that never break in the test; the reported errors are the plain Eq. 1 errors.
NO_FRACTURE_PENALTY = 25.0


def full_params(candidate, base=None):
    """Table 1 parameters with the candidate's values; ks = SHEAR_RATIO * kn."""
    p = dict(base or cases.table1_parameters())
    p.update(candidate)
    for m in cases.MATERIAL_ROWS + tuple(cases.PAIR_ROWS):
        if f"kn_{m}" in p:
            p[f"ks_{m}"] = SHEAR_RATIO * p[f"kn_{m}"]
    return p


PRESS_VALUES = ("peak", "first-fracture")
FIRST_FRACTURE_STOP = 0.3e-3  # m of press travel simulated past the first fracture


REPLICATES = (1, 3)


def calibration_resolution(radius_mm, press_value="peak", packing="rings", replicates=1):
    """The cases' resolution. Scored by the first fracture, a press run ends 0.3 mm of travel
    after it: its rows up to the fracture, and so the value scored, are the whole run's
    (cases._stop_block); scored by the largest load, it needs the whole travel. With three
    replicates they differ in diameter as the report's (cases.FULL: x 1.00, 0.97, 1.03);
    replicate 1 is the single specimen's deck, so its runs are shared."""
    if replicates not in REPLICATES:
        raise ValueError(f"replicates: expected one of {REPLICATES}, got {replicates}")
    return dataclasses.replace(
        cases.CALIBRATION, particle_radius=radius_mm * 1e-3,
        stop_after_first_fracture=FIRST_FRACTURE_STOP if press_value == "first-fracture"
        else None, packing=packing,
        replicate_scatter=cases.FULL.replicate_scatter if replicates > 1 else None)


def press_case_value(case, press_value="peak"):
    """(simulated value, no fracture peak) of a logged press case.

    "peak": the largest load of the travel (Table 2's column as the paper's Fig. 9 marks it);
    no fracture when that is the load at the end of the travel. "first-fracture": the load
    where the press force first drops 10 % below its running maximum with bonds broken since
    (observables.first_fracture_peak), the paper's "compression force that resulted in a
    fracture" without the re-loading of the crushed section that follows; no fracture when the
    load never dropped before the end of the travel (first peak = overall peak, at the end)."""
    if press_value == "peak":
        if case.get("stopped_after_first_fracture"):
            return None, False  # the run ended before its largest load: no value
        return case.get("value"), bool(case.get("peak_at_travel_end"))
    first = case.get("first_fracture_peak")
    if first is None:
        return None, False
    peak = case.get("peak_force")
    at_end = bool(case.get("peak_at_travel_end")) and (peak is None or first >= peak)
    return first, at_end


def simulated_value(result, test, node, press_value="peak"):
    """(value, no fracture peak) of a node's test: the mean over its simulated replicates
    (cases <test>_node<n>_r1, _r2, ...), so three specimens of different size average out
    the packing's scatter (STALK_MODEL.md); no peak if a replicate has none; None if a
    replicate has no value."""
    prefix = f"{test}_node{node}_r"
    got = [c for name, c in sorted(result["cases"].items()) if name.startswith(prefix)]
    values, no_peak = [], False
    for case in got or [{}]:
        if test == "impact":
            v, flat = case.get("value"), False
        else:
            v, flat = press_case_value(case, press_value)
        if v is None:
            return None, False
        values.append(v)
        no_peak = no_peak or flat
    return sum(values) / len(values), no_peak


def row_errors(result, nodes, rows, penalty=0.0, press_value="peak"):
    """{test: [Eq. 1 errors in %]} over the Table 2 rows of `nodes` (plus `penalty` for a
    press case without a fracture peak; `press_value` as press_case_value), each row against
    the mean of the node's simulated replicates (simulated_value)."""
    errs = {t: [] for t in cases.TESTS}
    for r in rows:
        node = int(r["node_number"])
        if node not in nodes:
            continue
        for t in cases.TESTS:
            sim, no_peak = simulated_value(result, t, node, press_value)
            test = float(r[TEST_COLUMN[t]])
            extra = penalty if no_peak else 0.0
            errs[t].append(100 * abs(test - sim) / test + extra if sim is not None
                           else float("nan"))
    return errs


def make_objective(nodes, rows, penalty=NO_FRACTURE_PENALTY, press_value="peak"):
    def objective(result):
        errs = row_errors(result, nodes, rows, penalty, press_value)
        rms = [math.sqrt(sum(e * e for e in v) / len(v)) for v in errs.values()]
        if any(not math.isfinite(x) for x in rms):
            raise ValueError("a case has no value")
        return sum(rms) / len(rms)
    return objective


def _log_lines_where(path, bad_case):
    """Line numbers of the logged candidates with a case (name, result) that `bad_case`
    rejects; none for a missing log."""
    bad = []
    if not os.path.exists(path):
        return bad
    with open(path) as f:
        for i, line in enumerate(f, 1):
            try:
                rec = json.loads(line)
            except ValueError:
                continue  # calibration.CalibrationLog reports unreadable lines itself
            got = (rec.get("result") or {}).get("cases") or {}
            if any(bad_case(name, c) for name, c in got.items()):
                bad.append(i)
    return bad


def log_without_first_fracture(path):
    """Line numbers of logged candidates whose press cases lack first_fracture_peak (logs
    written before calibrate.py stored it): such a log cannot be scored by first fracture."""
    return _log_lines_where(path, lambda name, c: name.split("_")[0] != "impact"
                            and "first_fracture_peak" not in c)


def log_stopped_after_first_fracture(path):
    """Line numbers of logged candidates with a press case that ended after its first
    fracture (--press-value first-fracture): such a log cannot be scored by the largest load."""
    return _log_lines_where(path, lambda name, c: bool(c.get("stopped_after_first_fracture")))


def mpi_world():
    """COMM_WORLD when started by mpiexec on more than one rank, else None (a plain run does
    not initialise MPI at all)."""
    if not any(k in os.environ for k in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK")):
        return None
    from mpi4py import MPI
    world = MPI.COMM_WORLD
    return world if world.Get_size() > 1 else None


def make_evaluator(nodes, res, runs_dir, jobs, stalkdem, ranks=1, comm=None, fixed=None,
                   replicates=1):
    """Runs a batch's cases: `jobs` at a time on this process and, under mpiexec, case i on
    rank i mod size; every rank gets every result (allgather), so every rank's engine takes the
    same next step."""
    def evaluate_batch(candidates):
        tasks = []
        for cand in candidates:
            # `fixed`: the parameters a block calibration holds. They name the run folders
            # together with the free ones, so blocks from different starts never share one.
            # A radius other than the paper's, or a packing other than the rings, names the
            # folders too (the same set at another resolution is another simulation).
            resolution = ({} if res.particle_radius == cases.PAPER_RADIUS
                          else {"particle_radius": res.particle_radius})
            if res.packing != "rings":  # another packing is another specimen
                resolution[f"packing_{res.packing}"] = 1.0
            key = calibration.param_key({**(fixed or {}), **cand, **resolution})[:16]
            p = full_params({**(fixed or {}), **cand})
            for c in cases.all_cases(replicates=tuple(range(1, replicates + 1)), nodes=nodes):
                tasks.append((key, c, p))
        rank, size = (comm.Get_rank(), comm.Get_size()) if comm else (0, 1)
        mine = [i for i in range(len(tasks)) if i % size == rank]
        with cf.ThreadPoolExecutor(max_workers=jobs) as pool:
            futs = {i: pool.submit(runner.run_case, tasks[i][1], tasks[i][2], res,
                                   os.path.join(runs_dir, tasks[i][0]), stalkdem, None, ranks)
                    for i in mine}
            got = {i: f.result() for i, f in futs.items()}
        if comm:
            for part in comm.allgather(got):
                got.update(part)
        done = [got[i] for i in range(len(tasks))]
        results = []
        per = len(cases.TESTS) * len(nodes) * replicates
        for i, _ in enumerate(candidates):
            chunk = done[i * per:(i + 1) * per]
            errors = [r["error"] for r in chunk if "error" in r]
            entry = {"cases": {r["case"]: {k: r.get(k) for k in
                                           ("value", "peak_force", "first_fracture_peak",
                                            "displacement_at_first_fracture",
                                            "displacement_at_peak", "energy_consumed",
                                            "bonds_broken", "peak_at_travel_end", "wall_s",
                                            "bonds_broken_by_pair_at_first_fracture",
                                            "stopped_after_first_fracture")}
                               for r in chunk}}
            if errors:
                entry["error"] = "; ".join(errors)[:2000]
            results.append(entry)
        return results
    return evaluate_batch


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", type=int, nargs="+", default=list(cases.NODES),
                    choices=cases.NODES, help="Table 2 nodes to calibrate on (default: 2 4 6 8)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--jobs", type=cli_args.at_least(1), default=os.cpu_count() or 2,
                    help="cases run side by side")
    ap.add_argument("--ranks", type=cli_args.at_least(1), default=1,
                    help="MPI ranks per case (mpiexec -n); jobs x ranks cores in all")
    ap.add_argument("--runs-dir", help="case folders (default OUT/runs); give the main "
                    "calibration's to reuse its simulations, e.g. for the hold-out")
    ap.add_argument("--doe", type=cli_args.at_least(1), default=14)
    ap.add_argument("--rounds", type=cli_args.at_least(0), default=3)
    ap.add_argument("--batch", type=cli_args.at_least(1), default=2)
    ap.add_argument("--polish", type=cli_args.at_least(0), default=10)
    ap.add_argument("--model", choices=("softening", "brittle"), default="softening",
                    help="softening bonds with calibrated fracture energies (default), or the "
                    "paper's brittle parallel bonds")
    ap.add_argument("--start", help="a parameters JSON (e.g. calibrated_parameters.json): "
                    "the starting point, and the values of the parameters that --free leaves "
                    "fixed")
    ap.add_argument("--free", nargs="+", help="calibrate only these parameters (a block "
                    "calibration, e.g. kn_upper rb_upper gf_upper on --nodes 6 8); also a "
                    "skin-pulp pair's own kn, rb or gf (e.g. rb_lower_pulp), which otherwise "
                    "takes the pulp row's as in Table 1")
    ap.add_argument("--no-fracture-penalty", type=cli_args.at_least(0.0, float),
                    default=NO_FRACTURE_PENALTY,
                    help="percentage points added to a press case whose largest load is the "
                    "force at the end of the travel (no fracture peak); default %(default)s. A "
                    "large value (100) admits only stalks that break in every press test")
    ap.add_argument("--contact-moduli", choices=("start", "softened", "measured"),
                    default="start", help="the stalk's Hertz-Mindlin contact moduli, held fixed: "
                    "those of --start (INPUTS.md's softened 22 / 20 / 2 MPa when it gives none; "
                    "the default), the softened ones, or the measured compression moduli "
                    "163 / 163 / 48 MPa [A24] (the result carries them as E_lower, E_upper, "
                    "E_pulp)")
    ap.add_argument("--press-value", choices=PRESS_VALUES, default="peak",
                    help="the bending and compression value compared with Table 2: the "
                    "largest load of the travel (default), or the load at the first fracture "
                    "(the first 10 %% drop below the running maximum with bonds broken; "
                    "calibrate.press_case_value)")
    ap.add_argument("--particle-radius", type=cli_args.above(0.0),
                    default=cases.PAPER_RADIUS * 1e3,
                    metavar="MM", help="particle radius in mm (default: the paper's 2 mm); "
                    "the set is given at 2 mm and rescaled (cases.rescaled_for_radius)")
    ap.add_argument("--packing", choices=("rings", "hex_core"), default="rings",
                    help="how the specimens' sections are filled inside the skin ring "
                    "([[stalk]] packing, STALK_MODEL.md; default rings, as every committed "
                    "result)")
    ap.add_argument("--replicates", type=int, choices=REPLICATES, default=1,
                    help="specimens simulated per node and test (default 1); 3: diameters "
                    "x 1.00, 0.97, 1.03 (cases.FULL), each Table 2 row compared with their mean "
                    "(simulated_value), three times the simulations per candidate")
    ap.add_argument("--stalkdem", default=runner.default_stalkdem())
    a = ap.parse_args(argv)
    if not 0.2 <= a.particle_radius <= 4.0:
        ap.error(f"--particle-radius {a.particle_radius}: expected 0.2 to 4 (mm)")
    res = calibration_resolution(a.particle_radius, a.press_value, a.packing, a.replicates)
    comm = mpi_world()
    rank = comm.Get_rank() if comm else 0
    nodes = tuple(a.nodes)
    try:
        dims = space(a.model, a.free)
    except ValueError as e:
        ap.error(str(e))
    sections = set(cases.section_of(n) for n in nodes)
    for name in dims.names:
        sec = name.split("_")[1]
        if sec != "pulp" and sec not in sections:
            ap.error(f"{name} acts on the {sec} section only: calibrate it on at least one "
                     f"node of that section (--nodes)")
    os.makedirs(a.out, exist_ok=True)
    log = os.path.join(a.out, "candidates.jsonl")
    if comm:
        # Every rank runs the same engine; only rank 0 writes the real log. The others replay
        # a private copy taken before rank 0 touches the file, and append the same lines.
        if rank > 0:
            private = os.path.join(a.out, f".candidates.rank{rank}.jsonl")
            if os.path.exists(log):
                shutil.copyfile(log, private)
            elif os.path.exists(private):
                os.remove(private)
            log = private
        comm.Barrier()
    if a.press_value != "peak":  # every rank: they must all stop together
        stale = log_without_first_fracture(log)
        if stale:
            ap.error(f"{log}: lines {stale[:5]} have press cases without first_fracture_peak "
                     f"(logged before it was stored); --press-value {a.press_value} needs a new "
                     f"--out")
    else:
        cut = log_stopped_after_first_fracture(log)
        if cut:
            ap.error(f"{log}: lines {cut[:5]} have press runs that ended after their first "
                     f"fracture (--press-value first-fracture), so their largest load is not "
                     f"the whole travel's; --press-value peak needs a new --out")
    rows = cases.table2_rows()
    start = {"kn_lower": 3e12, "rb_lower": 0.4e-3, "kn_upper": 3e12, "rb_upper": 0.4e-3,
             "kn_pulp": 1e11, "rb_pulp": 1.5e-3}
    if a.model == "softening":
        # The brittle calibration's optimum with fracture energies that gave impact energies
        # near the tests at nodes 2 and 8 in a trial run.
        start = {"kn_lower": 1.92e11, "rb_lower": 0.418e-3, "kn_upper": 2.18e12,
                 "rb_upper": 0.568e-3, "kn_pulp": 9.83e9, "rb_pulp": 1.109e-3,
                 "gf_lower": 2e4, "gf_upper": 5e4, "gf_pulp": 5e4}
    if a.start:
        try:
            with open(a.start) as f:
                start = dict(json.load(f)["parameters"])
        except (OSError, ValueError, KeyError, TypeError) as e:
            ap.error(f"--start {a.start}: expected a JSON object with a \"parameters\" "
                     f"object (as calibrated_parameters.json): {e}")
        for row, parent in cases.PAIR_ROWS.items():  # a pair starts from its parent row
            for k in ("kn", "rb", "gf"):
                if f"{k}_{row}" in dims.names and f"{k}_{row}" not in start:
                    start[f"{k}_{row}"] = start.get(f"{k}_{parent}")
        missing = [n for n in dims.names if start.get(n) is None]
        if missing:
            ap.error(f"--start {a.start}: no value for {missing}")
    if a.contact_moduli == "softened":
        for k in cases.CONTACT_MODULUS_KEYS:
            start.pop(k, None)
    elif a.contact_moduli == "measured":
        start.update(cases.measured_contact_moduli())
    fixed = {k: v for k, v in start.items() if k not in dims.names}
    t0 = time.time()
    summary = calibration.Calibration(
        dims,
        make_evaluator(nodes, res, a.runs_dir or os.path.join(a.out, "runs"),
                       a.jobs, a.stalkdem, a.ranks, comm, fixed, a.replicates),
        make_objective(nodes, rows, a.no_fracture_penalty, a.press_value), log,
        n_doe=a.doe, initial=[{n: start[n] for n in dims.names}], n_iter=a.rounds, batch_size=a.batch,
        polish_evals=a.polish, polish_fatol=0.2, seed=5, verbose=rank == 0,
        # a log's candidates are reused only with the same held values, nodes and resolution
        context={"fixed": calibration.param_key(fixed), "nodes": sorted(nodes),
                 "particle_radius": res.particle_radius, "model": a.model,
                 **({} if a.packing == "rings" else {"packing": a.packing}),
                 **({} if a.replicates == 1 else {"replicates": a.replicates})}).run()
    if rank > 0:
        return
    params = {**fixed, **summary["best_params"]}
    best = {"nodes": list(nodes), "model": a.model, "parameters": params,
            "free": list(dims.names), "start": a.start,
            "contact_moduli": {k: cases.material_parameters(params=params)[k]
                               for k in cases.CONTACT_MODULUS_KEYS},
            "deck_parameters": full_params(params),
            "objective_mean_rms_percent": summary["best_objective"],
            "no_fracture_penalty": a.no_fracture_penalty,
            "press_value": a.press_value,
            "particle_radius": res.particle_radius,
            "packing": a.packing,
            "replicates": a.replicates,
            "errors_percent": row_errors(summary["best_result"], nodes, rows,
                                         press_value=a.press_value),
            "evaluations": summary["n_evaluations"], "new": summary["n_new"],
            "from_log": summary["n_from_log"], "failed": summary["n_failed"],
            "simulations": (summary["n_evaluations"] * len(nodes) * len(cases.TESTS) *
                            a.replicates),
            "wall_seconds_this_run": time.time() - t0}
    with open(os.path.join(a.out, "best.json"), "w") as f:
        json.dump(best, f, indent=1, default=float)
    print(json.dumps(best, indent=1, default=float))


if __name__ == "__main__":
    main()
