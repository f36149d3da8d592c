"""Runs one case of the paper's tests with stalkdem and reduces it to its observables.

Used by suite.py (Table 2 report), calibrate.py and rate_study.py. A case's folder keeps its
deck, the stalkdem outputs and result.json; a folder whose result.json was made from the same
deck text by the same stalkdem executable (its SHA-256) is reused, so an interrupted suite or
calibration does not rerun finished cases, and a rebuilt stalkdem (a changed stalk builder or
kernel leaves the deck text as it was) never gets another build's results. A reused folder
whose result.json an older reduction wrote (REDUCTION) is reduced again from its files.
"""

import csv
import functools
import hashlib
import json
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))
sys.path.insert(0, HERE)

import cases  # noqa: E402
import observables  # noqa: E402

MATERIAL_NAMES = ["lower_skin", "upper_skin", "inner_pulp", "steel"]  # cases.py deck order
CONTACT_FORCE = 0.2  # N: the press or hammer load that counts as first contact
# Version of the reduction of a finished run to its result (reduce_press, reduce_impact,
# _reduce). A reused folder whose result.json has another is reduced again from its files,
# not run again: 2 = the first-fracture load counts only drops with bonds broken; 3 = the
# displacement at the first fracture is kept too; 4 = and which bonds it broke, by pair.
REDUCTION = 4


def default_stalkdem():
    root = os.path.normpath(os.path.join(HERE, "..", ".."))
    return os.environ.get("STALKDEM", os.path.join(root, "build", "stalkdem"))


def child_env():
    """The environment for a stalkdem child: without the MPI launcher's variables, so that a
    driver itself started by mpiexec (calibrate.py on several ranks) starts each simulation as
    a job of its own instead of a process of the driver's MPI job."""
    return {k: v for k, v in os.environ.items()
            if not k.startswith(("OMPI_", "PMIX_", "OPAL_", "PRTE_", "PMI_"))}


def critical_dt(stalkdem, deck_path):
    # The deck's own step is an estimate; only the critical step is wanted here.
    out = subprocess.run([stalkdem, "check", deck_path, "--set", "simulation.allow_unsafe_dt=true"],
                         capture_output=True, text=True, env=child_env())
    if out.returncode != 0:
        raise RuntimeError(f"stalkdem check {deck_path} failed:\n{out.stderr or out.stdout}")
    m = re.search(r"critical dt\s+([0-9.eE+-]+) s", out.stdout)
    if not m:
        raise RuntimeError(f"stalkdem check {deck_path}: no 'critical dt' line")
    return float(m.group(1))


def _curve(ts):
    """Press displacement from first contact (m, positive down) and load (N, positive)."""
    f = ts["press_fz"]
    d = -ts["press_dz"]
    touching = [i for i, v in enumerate(f) if v > CONTACT_FORCE]
    if not touching:
        return [], [], None
    i0 = touching[0]
    return [x - d[i0] for x in d[i0:]], list(f[i0:]), i0


def reduce_press(ts, run_dir):
    disp, force, i0 = _curve(ts)
    if i0 is None:
        return {"error": "the press never touched the specimen"}
    feats = observables.curve_features(disp, force)
    first, dropped = observables.first_fracture_samples(
        force, bonds_broken=list(ts["bonds_broken"][i0:]))
    k = feats["peak_index"] + i0
    work_to_peak = ts["press_work_on_particles"][k] - ts["press_work_on_particles"][i0]
    ke = ts["kinetic_translational"][i0:k + 1] + ts["kinetic_rotational"][i0:k + 1]
    with open(os.path.join(run_dir, "curve.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["displacement_m", "force_N", "bonds_broken"])
        for j, (x, y) in enumerate(zip(disp, force)):
            w.writerow([f"{x:.9g}", f"{y:.9g}", int(ts["bonds_broken"][i0 + j])])
    return {
        "peak_force": feats["peak_force"],
        "displacement_at_peak": feats["displacement_at_peak"],
        "initial_stiffness": feats["initial_stiffness"],
        "post_peak_drop": feats["post_peak_drop"],
        "energy_to_peak": feats["energy_to_peak"],
        "work_to_peak": work_to_peak,
        "kinetic_max_over_work": float(max(ke) / work_to_peak) if work_to_peak > 0 else None,
        # A peak in the last 2 % of the record is the end of the press travel, not a fracture:
        # the force was still rising when the run ended.
        "peak_at_travel_end": bool(feats["peak_index"] >= 0.98 * (feats["n_points"] - 1)),
        "first_fracture_peak": force[first] if first is not None else 0.0,
        "displacement_at_first_fracture": disp[first] if first is not None else None,
        # the sample where the load had fallen: the bonds broken by then are the fracture's
        "first_fracture_drop_time": float(ts["time"][i0 + dropped]) if dropped is not None
        else None,
        "value": feats["peak_force"],
    }


def reduce_impact(ts):
    e = ts["hammer_kinetic"] + ts["hammer_potential"]
    t = ts["time"]
    touch = observables.first_contact_time(t, ts["body_contacts"])
    if touch is None:
        return {"error": "the hammer never touched the specimen"}
    r = observables.impact_energy(t, e, touch, window=max(t[-1] * 0.05, 2 * (t[1] - t[0])))
    return {
        "energy_before": r["energy_before"],
        "energy_after": r["energy_after"],
        "energy_consumed": r["consumed"],
        "work_on_particles": float(ts["hammer_work_on_particles"][-1]),
        "value": r["consumed"],
    }


@functools.lru_cache(maxsize=8)
def _file_sha256(path, mtime_ns, size):  # mtime and size: a rebuilt file is hashed again
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def executable_sha256(path):
    """SHA-256 of the stalkdem executable (None when it cannot be read: nothing is reused)."""
    try:
        st = os.stat(path)
        return _file_sha256(os.path.realpath(path), st.st_mtime_ns, st.st_size)
    except OSError:
        return None


def run_case(case, params, res, root, stalkdem=None, materials=None, ranks=1, extra=""):
    """Runs `case` under `root`/<case name>/ and returns its result dict (never raises for a
    failed simulation: the result then has an 'error' entry). `extra` is deck text appended
    to the case's deck (the gap diagnosis's [[effects]] tables)."""
    stalkdem = stalkdem or default_stalkdem()
    run_dir = os.path.join(root, case.name)
    os.makedirs(run_dir, exist_ok=True)
    text = cases.deck(case, params, res, materials=materials) + extra
    digest = hashlib.sha256(text.encode()).hexdigest()
    binary = executable_sha256(stalkdem)
    result_path = os.path.join(run_dir, "result.json")
    if os.path.exists(result_path):
        with open(result_path) as f:
            old = json.load(f)
        if binary and old.get("deck_sha256") == digest and old.get("stalkdem_sha256") == binary:
            fresh = old.get("reduction") == REDUCTION or "error" in old
            if not fresh:
                try:
                    old.update(_reduce(case, run_dir), reduction=REDUCTION)
                    _write_result(result_path, old)
                    fresh = True
                except (OSError, ValueError, KeyError) as exc:  # files gone: run it again
                    print(f"{run_dir}: cannot reduce the finished run again ({exc}); rerunning",
                          file=sys.stderr)
            if fresh:
                old["reused"] = True  # not stored: this call ran nothing
                return _mark_cut(old, res)
    deck_path = os.path.join(run_dir, "deck.toml")
    with open(deck_path, "w") as f:
        f.write(text)
    t0 = time.time()
    try:
        dt = res.dt_fraction * critical_dt(stalkdem, deck_path)
        cmd = [stalkdem, "run", deck_path, "--out", run_dir, "--quiet",
               "--set", f"simulation.dt={dt:.6g}"]
        if ranks > 1:
            cmd = ["mpiexec", "--oversubscribe", "-n", str(ranks)] + (
                ["--allow-run-as-root"] if os.geteuid() == 0 else []) + cmd
        out = subprocess.run(cmd, capture_output=True, text=True, env=child_env())
        if out.returncode != 0:
            raise RuntimeError(f"stalkdem run failed ({out.returncode}):\n{out.stderr[-2000:]}")
        result = _reduce(case, run_dir)
    except Exception as exc:  # a failed case is a result too: logged, penalised, reported
        result = {"error": str(exc)}
    result.update({"case": case.name, "test": case.test, "node": case.node,
                   "replicate": case.replicate, "wall_s": time.time() - t0,
                   "deck_sha256": digest, "stalkdem_sha256": binary, "reduction": REDUCTION})
    _write_result(result_path, result)
    return _mark_cut(result, res)


def _mark_cut(result, res):
    """A press run that ended after its first fracture: its largest load is the largest
    before it, not the whole travel's (calibrate.press_case_value refuses it as a peak)."""
    result["stopped_after_first_fracture"] = bool(
        res.stop_after_first_fracture is not None and result.get("stopped_early"))
    return result


def _write_result(path, result):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(result, f, indent=1, default=float)
    os.replace(tmp, path)


def _reduce(case, run_dir):
    """The observables of the finished run in `run_dir` (its timeseries, summary, snapshot
    and broken bonds)."""
    ts = observables.read_timeseries(os.path.join(run_dir, "timeseries.csv"))
    result = reduce_impact(ts) if case.test == "impact" else reduce_press(ts, run_dir)
    with open(os.path.join(run_dir, "summary.json")) as f:
        summary = json.load(f)
    mats = observables.materials_from_snapshot(os.path.join(run_dir, "snapshots.h5"),
                                               MATERIAL_NAMES)
    brk = observables.break_summary(os.path.join(run_dir, "broken_bonds.csv"), mats,
                                    axis=2 if case.test == "impact" else 0,
                                    until=result.get("first_fracture_drop_time"))
    result.update({
        "bonds_formed": summary["bonds_formed"],
        "bonds_broken": summary["bonds_broken"],
        "bonds_broken_by_mode": brk["by_mode"],
        "bonds_broken_by_pair": brk["by_pair"],
        "bonds_broken_by_pair_at_first_fracture": brk.get("by_pair_until"),
        "fracture_location_m": brk["location"],
        "particles": summary["particles"],
        "steps": summary["steps"],
        "dt": summary["dt"],
        "stopped_early": summary.get("stopped_early", False),
    })
    return result
