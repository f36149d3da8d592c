"""The simulation side of the gap diagnosis: models (the calibrated baseline with relative
parameter changes and effects switched on), their evaluation over the paper's test cases, and
the observables each case gives.

A model is {"params": {name: change of ln(parameter)}, "effects": {name: magnitude}}: a
parameter is the calibrated value x exp(change), so no fitted step makes it negative. Its folder under
RUNS is named by a hash of that, and its cases reuse finished runs like runner.py's (a killed
study resumes where it stopped). The cases of a batch run side by side: --jobs at a time and,
under mpiexec, case i on rank i mod size (mpi4py), every rank receiving every result. Without
MPI, several threads may evaluate batches at once (the blind twins' refits): they share the
--jobs slots, and a case two of them ask for runs once.
"""

import concurrent.futures as cf
import csv
import hashlib
import json
import math
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "paper"))
sys.path.insert(0, HERE)

import calibrate  # noqa: E402  (runs/paper: full_params, mpi_world)
import cases  # noqa: E402
import effects  # noqa: E402
import observables as observables_mod  # noqa: E402  (postproc)
import runner  # noqa: E402

CALIBRATED = os.path.join(HERE, "..", "paper", "calibrated_parameters.json")
PRESS_FEATURES = ("peak", "d_peak", "k0", "drop", "energy", "rough")
IMPACT_FEATURES = ("energy",)
# The paper's Table 2 measures one feature per test: the one a real-data diagnosis can use.
MEASURED_FEATURE = {"impact": "energy", "bending": "peak", "compression": "peak"}


@dataclass
class Scope:
    """What a study simulates: tests x nodes, the calibration parameters whose Jacobian is
    projected out, and the effects considered."""
    tests: tuple = cases.TESTS
    nodes: tuple = cases.NODES
    params: tuple = ("kn_lower", "rb_lower", "gf_lower", "kn_upper", "rb_upper", "gf_upper",
                     "kn_pulp", "rb_pulp", "gf_pulp")
    effects: tuple = tuple(effects.CATALOGUE)
    param_step: float = 0.1      # step of the Jacobian in ln(parameter): x exp(0.1) = +10.5 %
    param_prior_sd: float = 0.3  # SD of ln(parameter) changes recalibration may make (ridge)
    noise_members: int = 6      # perturbed baselines for the simulation noise (heavy tails:
    #                             a perturbation can switch a bending specimen's fracture path)
    noise_prior_members: int = 6  # weight of the (test, feature) pool in each specimen's noise,
    #                               in members (Smyth 2004 moderated variance; None: pooled)
    far_chords: bool = False  # also simulate each effect at +-its plausible magnitude, so
    #                           that the naming can take the chord to where a large effect lies
    realisations: int = 1  # a model with a scatter switched on is the mean over this many
    #                        realisations of its random field (seeds 1..K; a blind twin's
    #                        11..10+K): Table 2's values are means over specimens, each stalk
    #                        its own realisation. 1: one realisation, seed 1, the twins' too
    res: object = field(default=cases.DEFAULT)

    def case_list(self):
        return cases.all_cases(nodes=self.nodes, tests=self.tests)

    def keys(self):
        """Observable keys in a fixed order: test, node, feature."""
        out = []
        for c in self.case_list():
            feats = IMPACT_FEATURES if c.test == "impact" else PRESS_FEATURES
            out += [{"test": c.test, "node": c.node, "feature": f} for f in feats]
        return out


def key_name(k):
    return f"{k['test']}:{k['node']}:{k['feature']}"


def baseline_parameters(path=CALIBRATED):
    """The baseline's calibrated parameters: the 'parameters' table of a calibration result
    (runs/paper/calibrated_parameters.json is the format), checked to hold the calibrated
    set's names with positive finite values; a ValueError names the file and the key."""
    try:
        with open(path) as f:
            params = json.load(f).get("parameters")
    except (json.JSONDecodeError, AttributeError) as exc:
        raise ValueError(f"{path}: expected a JSON object with a 'parameters' table "
                         f"({exc})") from None
    if path == CALIBRATED:
        return params
    if not isinstance(params, dict):
        raise ValueError(f"{path}: expected a 'parameters' table (as in {CALIBRATED})")
    wanted = set(baseline_parameters())
    missing, unknown = sorted(wanted - set(params)), sorted(set(params) - wanted)
    if missing or unknown:
        raise ValueError(f"{path}: parameters " + "; ".join(
            part for part in (f"missing {', '.join(missing)}" if missing else "",
                              f"unknown {', '.join(unknown)}" if unknown else "") if part)
            + f" (expected {', '.join(sorted(wanted))})")
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v <= 0:
            raise ValueError(f"{path}: parameters.{k} = {v!r}, expected a positive number")
    return params


def model(params=None, effect_magnitudes=None, noise_seed=0, realisations_from=0):
    """A model: ln-parameter changes, effect magnitudes and (for the simulation-noise
    members) the seed of a 2 % bond-strength perturbation. With Scope.realisations = K > 1 a
    scatter's random field is averaged over seeds realisations_from + 1 .. + K (Evaluator)."""
    m = {"params": dict(params or {}), "effects": dict(effect_magnitudes or {})}
    if noise_seed:
        if any(effects.CATALOGUE[n].scatter for n in m["effects"]):
            raise ValueError("a noise member perturbs bond strengths: no scatter effect with it")
        m["noise_seed"] = int(noise_seed)
    if realisations_from:
        m["realisations_from"] = int(realisations_from)
    return m


def has_scatter(m):
    return any(effects.CATALOGUE[n].scatter and v != 0 for n, v in m["effects"].items())


def realisations(m, k):
    """The models whose mean is m: with a scatter switched on and k > 1, m at the seeds
    realisations_from + 1 .. + k of the scatter's field (seed 1 is the plain model, its runs
    those of k = 1); else m alone. 'realisations_from' itself selects no run."""
    plain = {key: v for key, v in m.items() if key != "realisations_from"}
    if k <= 1 or not has_scatter(m):
        return [plain]
    first = m.get("realisations_from", 0) + 1
    return [plain if s == 1 else dict(plain, scatter_seed=s) for s in range(first, first + k)]


def model_id(m):
    text = json.dumps(m, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def deck_parameters(m, base):
    """The deck parameters of model m: the calibrated set, each listed parameter x exp(change)."""
    cand = dict(base)
    for name, change in m["params"].items():
        cand[name] = base[name] * math.exp(change)
    return calibrate.full_params(cand)


def roughness_of(force):
    """Total downward variation of a press force curve over its peak: the load drops of a
    cracking specimen (a smooth curve that falls once gives about its post-peak drop; many
    cracks give more)."""
    peak = max(force)
    return sum(max(0.0, a - b) for a, b in zip(force, force[1:])) / peak if peak > 0 else 0.0


def roughness(run_dir):
    """roughness_of() the press force after first contact (the run's curve.csv)."""
    with open(os.path.join(run_dir, "curve.csv"), newline="") as f:
        return roughness_of([float(r["force_N"]) for r in csv.DictReader(f)])


def curve_observables(displacement, force):
    """The press features of one measured or simulated force-displacement curve."""
    f = observables_mod.curve_features(displacement, force)
    return {"peak": f["peak_force"], "d_peak": f["displacement_at_peak"],
            "k0": f["initial_stiffness"], "drop": f["post_peak_drop"],
            "energy": f["energy_to_peak"], "rough": roughness_of(list(force))}


def observables(result, run_dir):
    """{feature: value} of one case's result.json."""
    if "error" in result:
        raise RuntimeError(f"{run_dir}: {result['error']}")
    if result["test"] == "impact":
        return {"energy": result["energy_consumed"]}
    return {"peak": result["peak_force"], "d_peak": result["displacement_at_peak"],
            "k0": result["initial_stiffness"], "drop": result["post_peak_drop"],
            "energy": result["energy_to_peak"], "rough": roughness(run_dir)}


class Evaluator:
    """Runs models over the scope's cases and returns their observable vectors."""

    def __init__(self, scope, runs_dir, jobs=2, stalkdem=None, base=None, log=print):
        self.scope, self.runs_dir, self.jobs = scope, runs_dir, max(1, jobs)
        self.stalkdem = stalkdem or runner.default_stalkdem()
        self.base = base or baseline_parameters()
        # Another baseline than the calibrated set gets its own folder prefix, so that studies
        # of different baselines can share a runs folder.
        self.prefix = "" if self.base == baseline_parameters() else hashlib.sha256(
            json.dumps(self.base, sort_keys=True).encode()).hexdigest()[:8] + "-"
        self.comm = calibrate.mpi_world()
        self.root = self.comm is None or self.comm.Get_rank() == 0
        self.log = log if self.root else (lambda *a: None)
        self.simulations = 0
        # Shared by every batch in flight: the simulations running at once, a lock per case
        # folder (two batches asking for one case: the second reuses the first's run), and the
        # wall time each case has taken so far (the longest go first).
        self._slots = threading.BoundedSemaphore(self.jobs)
        self._lock = threading.Lock()
        self._case_locks = {}
        self._wall = {}
        self.spread = {}

    def _folder(self, m):
        return os.path.join(self.runs_dir, self.prefix + model_id(m))

    def _task(self, m, case):
        run_dir = os.path.join(self._folder(m), case.name)
        with self._lock:
            case_lock = self._case_locks.setdefault(run_dir, threading.Lock())
        with case_lock, self._slots:
            r = runner.run_case(case, deck_parameters(m, self.base), self.scope.res,
                                self._folder(m), self.stalkdem,
                                extra=effects.blocks(case, m["effects"], m.get("scatter_seed")) +
                                effects.noise_block(m.get("noise_seed", 0)))
        if not r.get("reused", False):
            with self._lock:
                self._wall.setdefault(case.name, []).append(r.get("wall_s", 0.0))
        return r, run_dir

    def _longest_first(self, tasks, indices):
        """`indices` ordered by the mean wall time their case has taken so far, longest first
        (Graham 1969: longest-processing-time first keeps two slots busy to the end of a
        batch); cases not yet timed keep their order, ahead of the rest. Only when a run
        starts changes: every result is the same."""
        with self._lock:
            mean = {k: sum(v) / len(v) for k, v in self._wall.items() if v}
        return sorted(indices, key=lambda i: -mean.get(tasks[i][1].name, math.inf))

    def _record(self, models):
        """Each model's folder and its model.json, once per model (not per case), by rank 0
        alone (every rank's runs land in the same folders). Written once, through a temporary
        file renamed into place: twins side by side may ask for one model at the same time,
        and no reader may see half a file."""
        for m in models:
            folder = self._folder(m)
            os.makedirs(folder, exist_ok=True)
            path = os.path.join(folder, "model.json")
            if not self.root or os.path.exists(path):
                continue  # (the folder's name is the model's hash: an existing file is m)
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".model.", suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                json.dump(m, f, indent=1, sort_keys=True)
            os.replace(tmp, path)

    def __call__(self, models):
        """Observable vectors (lists in scope.keys() order), one per model: a model with a
        scatter switched on is the mean over its realisations (realisations()), whose SD per
        observable (n - 1 in the denominator) is kept in self.spread[model_id(model)]."""
        groups = [realisations(m, self.scope.realisations) for m in models]
        vectors = iter(self._evaluate([r for g in groups for r in g]))
        out = []
        for m, g in zip(models, groups):
            if len(g) == 1:
                out.append(next(vectors))
                continue
            vs = [next(vectors) for _ in g]
            mean = [sum(col) / len(col) for col in zip(*vs)]
            out.append(mean)
            self.spread[model_id(m)] = [
                math.sqrt(sum((v - mu) ** 2 for v in col) / (len(col) - 1))
                for col, mu in zip(zip(*vs), mean)]
        return out

    def _evaluate(self, models):
        self._record(models)
        tasks = [(m, c) for m in models for c in self.scope.case_list()]
        t0 = time.time()
        rank, size = (self.comm.Get_rank(), self.comm.Get_size()) if self.comm else (0, 1)
        mine = self._longest_first(tasks, [i for i in range(len(tasks)) if i % size == rank])
        with cf.ThreadPoolExecutor(max_workers=self.jobs) as pool:
            futs = {i: pool.submit(self._task, *tasks[i]) for i in mine}
            got = {}
            for i, fut in futs.items():
                r, d = fut.result()
                got[i] = {"obs": observables(r, d), "new": not r.get("reused", False),
                          "wall_s": r.get("wall_s", 0.0)}
        if self.comm:
            for part in self.comm.allgather(got):
                got.update(part)
        new = sum(1 for g in got.values() if g["new"])
        with self._lock:
            self.simulations += new
        self.log(f"evaluated {len(models)} model(s) x {len(self.scope.case_list())} cases: "
                 f"{new} new simulations, {time.time() - t0:.0f} s")
        n = len(self.scope.case_list())
        out = []
        for j, _ in enumerate(models):
            per_case = [got[j * n + k]["obs"] for k in range(n)]
            out.append(self._vector(per_case))
        return out

    def _vector(self, per_case):
        vec = []
        for c, obs in zip(self.scope.case_list(), per_case):
            feats = IMPACT_FEATURES if c.test == "impact" else PRESS_FEATURES
            vec += [float(obs[f]) for f in feats]
        return vec


def _mean_se(vals):
    mean = sum(vals) / len(vals)
    if len(vals) < 2:
        return mean, float("nan"), float("nan")
    sd = math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1))
    return mean, sd / math.sqrt(len(vals)), sd / mean


def _table2_header(rows, where):
    columns = [calibrate.TEST_COLUMN[t] for t in cases.TESTS]
    header = set(rows[0]) if rows else set()
    if "node_number" not in header or not header & set(columns):
        raise ValueError(f"{where}: expected a header with node_number and any of "
                         f"{', '.join(columns)} (runs/paper/data/table2_results.csv is the "
                         f"format); got {', '.join(sorted(header)) or 'no rows'}")


def _table2_number(text, where, line, column, kind=float):
    """`text` as a positive number (node numbers: an int); a ValueError names the place."""
    try:
        x = kind(text)
    except (TypeError, ValueError):
        x = float("nan")
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{where}, line {line}: {column} = {text!r}, expected "
                         + ("an internode number" if kind is int
                            else "a positive number (or empty: not measured)"))
    return x


def _table2_values(scope, path):
    """{(test, node): [replicate values]} of a Table 2 format CSV, checked: a ValueError names
    the file, the line and what was expected. Values at a node without a simulated specimen
    are left out aloud (stderr)."""
    rows = cases.table2_rows(path) if path else cases.table2_rows()
    where = path or "the paper's Table 2"
    _table2_header(rows, where)
    by = {}
    for line, r in enumerate(rows, start=2):
        node = _table2_number(r["node_number"], where, line, "node_number", int)
        for t in cases.TESTS:
            text = (r.get(calibrate.TEST_COLUMN[t]) or "").strip()
            if not text:
                continue
            x = _table2_number(text, where, line, calibrate.TEST_COLUMN[t])
            if path and t in scope.tests and node not in scope.nodes:
                print(f"{where}, line {line}: node {node} has no simulated specimen (nodes "
                      f"{', '.join(map(str, scope.nodes))}): its {t} value is left out",
                      file=sys.stderr)
            by.setdefault((t, node), []).append(x)
    if not any((t, n) in by for t in scope.tests for n in scope.nodes):
        raise ValueError(f"{where}: no measured value for the tests "
                         f"{', '.join(scope.tests)} at nodes "
                         f"{', '.join(map(str, scope.nodes))}")
    return by


def table2_measurements(scope, path=None):
    """Measured means and their standard errors (replicate SD / sqrt(n)) in the scope's key
    order, from a CSV in the format of runs/paper/data/table2_results.csv (default: that file,
    the paper's Table 2; columns node_number and any of impact_energy_test_J,
    bending_force_test_N, compression_force_test_N, one row per replicate). NaN where nothing
    is measured (curve features). A single replicate has no scatter of its own: its standard
    error is the paper's Table 2 replicate scatter of that test and node over sqrt(3). Also
    {(test, node): replicate CoV}."""
    by = _table2_values(scope, path)
    y, se, cov = [], [], {}
    for k in scope.keys():
        vals = by.get((k["test"], k["node"]))
        measured = bool(vals) and k["feature"] == MEASURED_FEATURE[k["test"]]
        mean, err, c = _mean_se(vals) if vals else (float("nan"),) * 3
        cov[(k["test"], k["node"])] = c
        y.append(mean if measured else float("nan"))
        se.append(err if measured else float("nan"))
    if path and any(math.isnan(e) for v, e in zip(y, se) if not math.isnan(v)):
        rse = relative_standard_error(scope)
        se = [rse[i] * abs(v) if not math.isnan(v) and math.isnan(e) else e
              for i, (v, e) in enumerate(zip(y, se))]
    return y, se, cov


def table2_replicate_scatter(scope, path=None):
    """In the scope's key order: the SD between the replicates of a Table 2 format CSV
    (default the paper's) and their number, for each test's measured feature; NaN and 0
    where fewer than two replicates are measured."""
    by = _table2_values(scope, path)
    sd, n = [], []
    for k in scope.keys():
        vals = by.get((k["test"], k["node"])) if k["feature"] == MEASURED_FEATURE[k["test"]] \
            else None
        ok = bool(vals) and len(vals) >= 2
        mean = sum(vals) / len(vals) if ok else 0.0
        sd.append(math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1)) if ok
                  else float("nan"))
        n.append(len(vals) if ok else 0)
    return sd, n


def add_curves(scope, y, se, curve_dir):
    """Measured force-displacement curves: DIR/<test>_node<N>[_r<k>].csv with columns
    displacement_m and force_N (press tests), one file per replicate. Their features replace
    the NaN entries of y (and a measured peak, which they include); the standard error is the
    replicates' SD / sqrt(n), or with one curve the Table 2 replicate scatter of that test."""
    import glob
    import re
    rse = relative_standard_error(scope)
    found = {}
    for path in sorted(glob.glob(os.path.join(curve_dir, "*.csv"))):
        m = re.fullmatch(r"(bending|compression)_node(\d+)(?:_r\d+)?\.csv",
                         os.path.basename(path))
        if not m:
            raise ValueError(f"{path}: expected <bending|compression>_node<N>[_r<k>].csv")
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        try:
            d = [float(r["displacement_m"]) for r in rows]
            fo = [float(r["force_N"]) for r in rows]
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{path}: expected numeric columns displacement_m, force_N ({exc})")
        try:
            features = curve_observables(d, fo)
        except ValueError as exc:  # (too short, not finite, never loaded: curve_features)
            raise ValueError(f"{path}: {exc}") from None
        found.setdefault((m.group(1), int(m.group(2))), []).append(features)
    for i, k in enumerate(scope.keys()):
        reps = found.get((k["test"], k["node"]))
        if reps:
            mean, err, _ = _mean_se([r[k["feature"]] for r in reps])
            y[i] = mean
            se[i] = err if math.isfinite(err) else rse[i] * abs(mean)
    return y, se


def relative_standard_error(scope):
    """Per key: the relative standard error of a 3-replicate mean, from Table 2's scatter of
    that test at that node (used for every feature of the test: the paper gives no curves)."""
    _, _, cov = table2_measurements(scope)
    return [cov[(k["test"], k["node"])] / math.sqrt(3) for k in scope.keys()]

