#!/usr/bin/python3
"""A generic, resumable, batch-parallel calibration engine.

The paper calibrated its bond parameters with 91 DEM runs by hand. Here the same search is
automated and made cheap to interrupt: every evaluated candidate is appended to a JSON Lines
log, and a rerun with the same log replays the same candidate sequence, taking the results of
the candidates already logged instead of running them again.

Strategy (all in unit-cube coordinates of a ParameterSpace, all seeded):
  1. design of experiments: a Latin hypercube (scipy.stats.qmc.LatinHypercube), optionally
     with caller-given starting points (e.g. the paper's Table 1), evaluated as one batch;
  2. surrogate rounds: a thin-plate-spline RBF (scipy.interpolate.RBFInterpolator, with
     smoothing, because DEM objectives are noisy) of the objective over all evaluated points;
     each round proposes the surrogate's minimisers (multi-start L-BFGS-B from the best of a
     dense seeded random sample) and exploration points (far from everything evaluated),
     ``batch_size`` candidates in all, evaluated as one batch;
  3. polish: bounded Nelder-Mead from the best point (its initial simplex evaluated as one
     batch), every evaluation again through the log.

The caller supplies ``evaluate_batch(list of param dicts) -> results`` (it may run the
candidates side by side in a process pool or on MPI ranks) and ``objective(result) -> float``.
Determinism: given the seed and the results, the candidate sequence is fixed, so a resumed
run asks for exactly the candidates an uninterrupted run would have asked for.

Run as a script for a demo on a cheap analytic function:  /usr/bin/python3 postproc/calibration.py
"""

import hashlib
import json
import math
import os
import time
import warnings

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.optimize import minimize
from scipy.stats import qmc

#: Objective of a failed evaluation (result None, or a dict with an 'error' key, or a
#: non-finite objective), unless the caller sets another.
DEFAULT_PENALTY = 1.0e6


class ParameterSpace:
    """Named parameters with bounds, mapped to and from the unit cube.

    ``params`` is a list of (name, low, high) or (name, low, high, log) tuples. A log
    parameter is uniform in log10 on the unit cube, which suits stiffnesses and strengths
    that span decades; it needs 0 < low.
    """

    def __init__(self, params):
        self.params = []
        for p in params:
            if len(p) == 3:
                name, low, high = p
                log = False
            elif len(p) == 4:
                name, low, high, log = p
            else:
                raise ValueError(f"a parameter is (name, low, high[, log]), got {p!r}")
            low, high, log = float(low), float(high), bool(log)
            if not (math.isfinite(low) and math.isfinite(high)) or not low < high:
                raise ValueError(f"parameter '{name}': need finite low < high, got {low}, {high}")
            if log and low <= 0.0:
                raise ValueError(f"parameter '{name}': a log parameter needs low > 0, got {low}")
            self.params.append((str(name), low, high, log))
        names = self.names
        if len(set(names)) != len(names):
            raise ValueError(f"repeated parameter names: {names}")
        if not names:
            raise ValueError("empty parameter space")

    @property
    def names(self):
        return [p[0] for p in self.params]

    @property
    def dim(self):
        return len(self.params)

    def to_physical(self, u):
        """{name: value} of a unit-cube point (clipped to the cube)."""
        u = np.clip(np.asarray(u, dtype=float).ravel(), 0.0, 1.0)
        if u.size != self.dim:
            raise ValueError(f"a point has {u.size} coordinates, the space {self.dim}")
        out = {}
        for ui, (name, low, high, log) in zip(u, self.params):
            if log:
                value = 10.0 ** (math.log10(low) + ui * (math.log10(high) - math.log10(low)))
            else:
                value = low + ui * (high - low)
            out[name] = float(min(max(value, low), high))  # no rounding past the bounds
        return out

    def to_unit(self, values):
        """Unit-cube coordinates (numpy array) of a {name: value} dict."""
        missing = [n for n in self.names if n not in values]
        if missing:
            raise ValueError(f"missing parameter(s) {missing}")
        u = np.empty(self.dim)
        for i, (name, low, high, log) in enumerate(self.params):
            v = float(values[name])
            if log:
                if v <= 0.0:
                    raise ValueError(f"parameter '{name}' = {v} is not positive (log scale)")
                u[i] = (math.log10(v) - math.log10(low)) / (math.log10(high) - math.log10(low))
            else:
                u[i] = (v - low) / (high - low)
        return u


def param_key(params):
    """Stable hash of a parameter dict: names sorted, values rounded to 12 significant digits.

    Rounding makes the key robust to the last bits of a value that went through a text
    format; 12 digits still separate any two candidates an optimiser would distinguish.
    """
    items = [[str(k), format(float(params[k]), ".11e")] for k in sorted(params)]
    text = json.dumps(items, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def _jsonable(value):
    """Turn numpy scalars and arrays into plain Python for json.dumps."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (set, tuple)):
        return list(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _roundtrip(result):
    """The result as it reads back from the log (so fresh and replayed results are equal)."""
    return json.loads(json.dumps(result, default=_jsonable, allow_nan=True))


def is_failure(result):
    """True for a failed evaluation: None, or a dict with an 'error' key."""
    return result is None or (isinstance(result, dict) and "error" in result)


class CalibrationLog:
    """Append-only JSON Lines log of evaluated candidates, keyed by param_key.

    Each line is one candidate: key, params, result, objective, wall_s (seconds between this
    result's arrival and the previous one's, or the batch start), phase, and a time stamp.
    Lines are written with flush + fsync so that a killed process loses at most the line it
    was writing. On opening, such a partial last line is dropped with a warning (and cut off
    the file, so the next record starts on a clean line); other unreadable lines are skipped
    with a warning. A key logged twice keeps its first record.
    """

    def __init__(self, path):
        self.path = None if path is None else os.fspath(path)
        self.records = {}
        self.n_lines = 0
        if self.path is not None and os.path.exists(self.path):
            self._load()

    def _load(self):
        with open(self.path, "rb") as f:
            data = f.read()
        good_end = 0  # byte offset after the last complete, readable line
        pos = 0
        line_no = 0
        while pos < len(data):
            nl = data.find(b"\n", pos)
            last = nl < 0
            end = len(data) if last else nl + 1
            line = data[pos:end].strip()
            line_no += 1
            pos = end
            if not line:
                good_end = end if not last else good_end
                continue
            try:
                rec = json.loads(line.decode("utf-8"))
                if not isinstance(rec, dict) or "key" not in rec or "params" not in rec:
                    raise ValueError("not a candidate record")
            except (ValueError, UnicodeDecodeError) as err:
                if last:
                    warnings.warn(f"{self.path}: ignoring a partially written last line "
                                  f"{line_no} ({err})", RuntimeWarning, stacklevel=3)
                else:
                    warnings.warn(f"{self.path}:{line_no}: skipping an unreadable line ({err})",
                                  RuntimeWarning, stacklevel=3)
                    good_end = end
                continue
            if last:
                # A complete JSON record without its newline: keep it, end the line.
                with open(self.path, "ab") as f:
                    f.write(b"\n")
                    f.flush()
                    os.fsync(f.fileno())
                end = len(data) + 1
            good_end = end
            self.n_lines += 1
            self.records.setdefault(rec["key"], rec)
        if good_end < len(data):
            with open(self.path, "r+b") as f:
                f.truncate(good_end)
                f.flush()
                os.fsync(f.fileno())

    def get(self, key):
        return self.records.get(key)

    def append(self, record):
        """Add a record in memory and, with a path, as one fsynced line of the file."""
        self.records.setdefault(record["key"], record)
        if self.path is None:
            return
        line = json.dumps(record, default=_jsonable, allow_nan=True, sort_keys=True)
        directory = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(directory, exist_ok=True)
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.n_lines += 1


class Calibration:
    """Minimise ``objective(evaluate(params))`` over a ParameterSpace, resumably.

    Arguments:
      space: ParameterSpace.
      evaluate_batch: callable(list of {name: value}) -> list (or an iterable yielding, in
        order) of results, one per candidate. A result is any JSON-serialisable value; None
        or a dict with an 'error' key marks a failed run. If it yields lazily (e.g.
        ``pool.imap``), each result is logged as soon as it arrives. An exception propagates
        (the candidates logged so far are kept for the resumed run).
      objective: callable(result) -> float, lower is better. It always receives the result as
        read back from JSON (lists instead of tuples, string dict keys), for fresh and
        logged candidates alike, so a resumed run computes the same numbers.
      log_path: JSON Lines file (None: in memory only, nothing resumes).
      n_doe: number of Latin-hypercube points; initial: optional list of param dicts
        evaluated in the same first batch (e.g. the paper's values).
      n_iter: surrogate rounds; batch_size: candidates per round (e.g. the number of
        parallel workers); n_exploit: how many of them are surrogate minimisers (default
        ceil(batch_size / 2)), the rest explore.
      polish_evals: Nelder-Mead function-evaluation budget (0: no polish); polish_step:
        initial simplex edge in unit coordinates; polish_xatol / polish_fatol: its
        stopping tolerances (unit coordinates / objective units).
      smoothing: RBF smoothing (on objectives standardised to unit variance).
      min_separation: a surrogate minimiser closer than this (Euclidean, unit coordinates)
        to an evaluated or already chosen point is dropped (an exploration point takes its
        place), so that no run is spent on a near-repeat.
      trust_radius: how far (per coordinate, unit cube) a surrogate minimisation may move
        from its start point.
      seed: seeds every random choice (LHS, samples, exploration).
      penalty: objective of failed evaluations; retry_failed: re-evaluate candidates whose
        logged result failed instead of reusing them.
      verbose: print one line per batch.
      context: what else the results depend on (JSON-serialisable, e.g. the parameters a
        block calibration holds, the data it fits, the resolution). Records carry its hash;
        a logged candidate of another context is refused, not reused (the key hashes only the
        calibrated parameters). Records without one (older logs) are reused.
    """

    def __init__(self, space, evaluate_batch, objective, log_path=None, *, n_doe=16,
                 initial=None, n_iter=5, batch_size=4, n_exploit=None, polish_evals=30,
                 polish_step=0.05, polish_xatol=1e-3, polish_fatol=1e-6, smoothing=1e-3,
                 min_separation=0.02, trust_radius=0.25, seed=0, penalty=DEFAULT_PENALTY,
                 retry_failed=False, verbose=False, context=None):
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        if n_doe < 0 or n_iter < 0 or polish_evals < 0:
            raise ValueError("n_doe, n_iter and polish_evals must be >= 0")
        self.space = space
        self.evaluate_batch = evaluate_batch
        self.objective = objective
        self.log = CalibrationLog(log_path)
        self.n_doe = int(n_doe)
        self.initial = [dict(p) for p in (initial or [])]
        self.n_iter = int(n_iter)
        self.batch_size = int(batch_size)
        self.n_exploit = (int(math.ceil(batch_size / 2)) if n_exploit is None
                          else max(0, min(int(n_exploit), batch_size)))
        self.polish_evals = int(polish_evals)
        self.polish_step = float(polish_step)
        self.polish_xatol = float(polish_xatol)
        self.polish_fatol = float(polish_fatol)
        self.smoothing = float(smoothing)
        self.min_separation = float(min_separation)
        self.trust_radius = float(trust_radius)
        self.seed = int(seed)
        self.penalty = float(penalty)
        self.retry_failed = bool(retry_failed)
        self.verbose = bool(verbose)
        self.context = None if context is None else hashlib.sha256(json.dumps(
            context, sort_keys=True, default=_jsonable).encode("utf-8")).hexdigest()[:16]
        # state of one run()
        self._evaluated = {}  # key -> (unit point, objective, result, params)
        self._order = []  # keys in the order first evaluated in this run
        self.n_new = 0
        self.n_from_log = 0

    # ---- evaluation through the log ----------------------------------------------------
    def _score(self, result):
        if is_failure(result):
            return self.penalty
        try:
            value = float(self.objective(result))
        except Exception as err:  # a malformed result is a failed run, not a crash
            warnings.warn(f"objective failed on a result ({err}); penalty used", RuntimeWarning)
            return self.penalty
        return value if math.isfinite(value) else self.penalty

    def _cached(self, key):
        rec = self.log.get(key)
        if rec is None:
            return None
        if self.retry_failed and is_failure(rec.get("result")):
            return None
        if None not in (self.context, rec.get("context")) and rec["context"] != self.context:
            raise ValueError(f"{self.log.path}: candidate {key} was logged with another context "
                             f"({rec['context']}, this run's {self.context}: other fixed "
                             f"parameters, data or resolution); give this run its own log")
        return rec

    def evaluate(self, units, phase, params=None):
        """Objectives of unit-cube points; only candidates not yet logged are run.

        ``params`` optionally gives the exact physical values of the points (the caller's
        initial points, which must not pick up the rounding of a unit-cube round trip).
        Duplicates (same key) within the batch or with earlier candidates are run once.
        Candidates enter the surrogate's data in batch order whether they were run or
        found in the log, so that a resumed run fits exactly the same surrogate.
        """
        points = [np.clip(np.asarray(u, dtype=float), 0.0, 1.0) for u in units]
        if params is None:
            params = [self.space.to_physical(u) for u in points]
        keys = [param_key(p) for p in params]
        todo = []
        logged = {}
        for u, p, k in zip(points, params, keys):
            if k in self._evaluated or k in logged or any(k == t[2] for t in todo):
                continue
            rec = self._cached(k)
            if rec is not None:
                logged[k] = rec
            else:
                todo.append((u, p, k))
        fresh = {}
        if todo:
            start = time.monotonic()
            last = start
            outputs = self.evaluate_batch([dict(t[1]) for t in todo])
            for (u, p, k), result in zip(todo, outputs):
                now = time.monotonic()
                result = _roundtrip(result)
                score = self._score(result)
                record = {"key": k, "params": p, "result": result, "objective": score,
                          "wall_s": now - last, "phase": phase, "time": time.time()}
                if self.context is not None:
                    record["context"] = self.context
                self.log.append(record)
                last = now
                fresh[k] = (score, result)
                self.n_new += 1
            if len(fresh) != len(todo):
                raise RuntimeError(f"evaluate_batch returned {len(fresh)} results for "
                                   f"{len(todo)} candidates")
        for u, p, k in zip(points, params, keys):
            if k in self._evaluated:
                continue
            if k in fresh:
                score, result = fresh[k]
            else:
                result = _roundtrip(logged[k].get("result"))
                score = self._score(result)
                self.n_from_log += 1
            self._evaluated[k] = (u, score, result, dict(p))
            self._order.append(k)
        if todo and self.verbose:
            best = min(v[1] for v in self._evaluated.values())
            print(f"[calibration] {phase}: {len(todo)} run(s) in "
                  f"{time.monotonic() - start:.1f} s, best objective so far {best:.6g}")
        return [self._evaluated[k][1] for k in keys]

    # ---- the strategy -----------------------------------------------------------------
    def _data(self):
        x = np.array([self._evaluated[k][0] for k in self._order])
        y = np.array([self._evaluated[k][1] for k in self._order])
        return x, y

    def _surrogate(self, x, y):
        """RBF of the standardised objective; failures are set to the worst success.

        Capping the penalties keeps one failed run from dominating the fit with a cliff.
        """
        ok = y < self.penalty
        if not np.any(ok):
            return None
        y = np.where(ok, y, np.max(y[ok]))
        scale = np.std(y)
        scale = scale if scale > 0 else 1.0
        ys = (y - np.mean(y)) / scale
        try:
            return RBFInterpolator(x, ys, kernel="thin_plate_spline", smoothing=self.smoothing,
                                   degree=1)
        except (np.linalg.LinAlgError, ValueError):
            return None

    def _min_distance(self, p, others):
        if len(others) == 0:
            return np.inf
        return float(np.min(np.linalg.norm(np.asarray(others) - p, axis=1)))

    def _propose(self, round_index):
        """One batch: surrogate minimisers first, then space-filling exploration points."""
        d = self.space.dim
        rng = np.random.default_rng([self.seed, 1, round_index])
        x, y = self._data()
        sep = self.min_separation
        chosen = []
        model = self._surrogate(x, y) if len(x) > d + 1 else None
        if model is not None and self.n_exploit > 0:
            # Starts: the best evaluated points and the best of a dense random sample. Each
            # local search stays within trust_radius of its start, because a thin-plate
            # spline extrapolates downhill into the unexplored corners of the cube.
            samples = rng.random((max(2000, 500 * d), d))
            values = model(samples)
            starts = list(x[np.argsort(y, kind="stable")[: 2 * self.n_exploit + 1]])
            starts += list(samples[np.argsort(values, kind="stable")[:2]])
            minima = []
            for s in starts:
                box = [(max(0.0, v - self.trust_radius), min(1.0, v + self.trust_radius))
                       for v in s]
                res = minimize(lambda p: float(model(p[None, :])[0]), s, method="L-BFGS-B",
                               bounds=box)
                minima.append((float(res.fun), np.clip(res.x, 0.0, 1.0)))
            # Then points around the best one at three scales, so that a minimiser that is
            # a near-repeat of an evaluated point gives way to the best nearby point that
            # is not; all candidates are ranked by the surrogate, at least sep apart.
            best_x = x[int(np.argmin(y))]
            local = [np.clip(best_x + rng.normal(0.0, scale, (200 * d, d)), 0.0, 1.0)
                     for scale in (0.1 * self.trust_radius, 0.3 * self.trust_radius,
                                   self.trust_radius)]
            local = np.vstack(local)
            cands = [m[1] for m in minima] + list(local) + list(samples)
            scores = np.concatenate([[m[0] for m in minima], model(local), values])
            for i in np.argsort(scores, kind="stable"):
                if len(chosen) >= self.n_exploit:
                    break
                p = cands[i]
                if self._min_distance(p, x) > sep and self._min_distance(p, chosen) > sep:
                    chosen.append(p)
        # Exploration: the sample point farthest from everything evaluated or chosen.
        pool = rng.random((max(1000, 200 * d), d))
        known = np.asarray(x, dtype=float).reshape(-1, d)
        if chosen:
            known = np.vstack([known, np.array(chosen)])
        nearest = np.full(len(pool), np.inf)
        for p in known:
            nearest = np.minimum(nearest, np.linalg.norm(pool - p, axis=1))
        while len(chosen) < self.batch_size:
            p = pool[int(np.argmax(nearest))]
            chosen.append(p)
            nearest = np.minimum(nearest, np.linalg.norm(pool - p, axis=1))
        return chosen

    def _polish(self):
        """Bounded Nelder-Mead from the best point; the initial simplex is one batch."""
        d = self.space.dim
        x, y = self._data()
        x0 = x[int(np.argmin(y))]
        simplex = [x0]
        for i in range(d):
            p = x0.copy()
            step = self.polish_step if x0[i] + self.polish_step <= 1.0 else -self.polish_step
            p[i] = x0[i] + step
            simplex.append(p)
        simplex = np.clip(np.array(simplex), 0.0, 1.0)
        self.evaluate(list(simplex), "polish")  # side by side; Nelder-Mead then hits the cache

        def f(u):
            return self.evaluate([u], "polish")[0]

        minimize(f, x0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * d,
                 options={"initial_simplex": simplex, "maxfev": self.polish_evals,
                          "xatol": self.polish_xatol, "fatol": self.polish_fatol})

    def run(self):
        """Run (or resume) the whole calibration; returns a summary dict.

        Summary keys: best_params, best_objective, best_result, best_key, best_unit,
        n_evaluations (distinct candidates of this sequence), n_new (run now), n_from_log
        (taken from the log), n_failed, wall_seconds, log_path.
        """
        t0 = time.monotonic()
        self._evaluated, self._order = {}, []
        self.n_new = self.n_from_log = 0
        first = [self.space.to_unit(p) for p in self.initial]
        first_params = [{n: float(p[n]) for n in self.space.names} for p in self.initial]
        for p, u in zip(first_params, first):
            if np.any(u < -1e-12) or np.any(u > 1.0 + 1e-12):
                raise ValueError(f"initial point {p} lies outside the parameter bounds")
        if self.n_doe > 0:
            lhs = qmc.LatinHypercube(d=self.space.dim, seed=self.seed).random(self.n_doe)
            first += list(lhs)
            first_params += [self.space.to_physical(u) for u in lhs]
        if not first:
            first = [np.full(self.space.dim, 0.5)]
            first_params = [self.space.to_physical(first[0])]
        self.evaluate(first, "doe", first_params)
        for r in range(self.n_iter):
            self.evaluate(self._propose(r), f"surrogate_{r}")
        if self.polish_evals > 0:
            self._polish()
        best = min(self._order, key=lambda k: self._evaluated[k][1])
        u, score, result, params = self._evaluated[best]
        return {
            "best_params": dict(params),
            "best_objective": float(score),
            "best_result": result,
            "best_key": best,
            "best_unit": [float(v) for v in u],
            "n_evaluations": len(self._order),
            "n_new": self.n_new,
            "n_from_log": self.n_from_log,
            "n_failed": sum(1 for k in self._order if self._evaluated[k][1] >= self.penalty),
            "wall_seconds": time.monotonic() - t0,
            "log_path": self.log.path,
        }


def calibrate(space, evaluate_batch, objective, log_path=None, **options):
    """Shorthand for Calibration(space, evaluate_batch, objective, log_path, **options).run()."""
    return Calibration(space, evaluate_batch, objective, log_path, **options).run()


def _demo():
    """Calibrate a shifted quadratic in the log10 of 4 parameters (minimum known exactly)."""
    import tempfile

    target = {"kn": 5.5e9, "ks": 5.5e8, "sigma": 1.4e8, "tau": 1.2e7}
    space = ParameterSpace([("kn", 1e8, 1e11, True), ("ks", 1e7, 1e10, True),
                            ("sigma", 1e6, 1e9, True), ("tau", 1e5, 1e8, True)])

    def evaluate_batch(batch):
        return [{"err": sum((math.log10(p[n]) - math.log10(target[n])) ** 2 for n in target)}
                for p in batch]

    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "calibration.jsonl")
        options = dict(n_doe=12, n_iter=6, batch_size=4, polish_evals=60, seed=1, verbose=True)
        out = calibrate(space, evaluate_batch, lambda r: r["err"], log, **options)
        again = calibrate(space, evaluate_batch, lambda r: r["err"], log, **options)
    print(f"best objective {out['best_objective']:.3g} after {out['n_new']} evaluations "
          f"({out['wall_seconds']:.2f} s)")
    for name in space.names:
        print(f"  {name:6s} found {out['best_params'][name]:.4g}  target {target[name]:.4g}")
    print(f"rerun with the same log: {again['n_new']} new, {again['n_from_log']} from the log, "
          f"same best: {again['best_params'] == out['best_params']}")


if __name__ == "__main__":
    _demo()
