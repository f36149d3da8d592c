#!/usr/bin/python3
"""Post-process a full hammer-crusher run: feed-to-discharge time, fragments, drive, throughput.

The crusher (runs/geometry/README.md section 4): rotor axis y, z up, chamber x^2 + z^2 < 0.3^2 m,
|y| < 0.15 m, feed chute on top over -0.1 < x < 0.1 m up to z = 0.6 m, outlet duct below to
z = -0.5 m. A run folder (``stalkdem run DECK --out RUN``) holds summary.json, timeseries.csv,
snapshots.h5, bodies.h5 (and checkpoint.h5); see postproc/FORMAT.md. This module reads

  - summary.json: run facts, and the monitor planes ``planes.<name>.first_time`` /
    ``particles_past`` / ``mass_past``, the outflow sink ``outflow.retired_particles`` /
    ``retired_mass`` / ``first_time`` and the feed rollers' ``feed.held_particles`` /
    ``held_mass``;
  - timeseries.csv: per body ``<body>_work_on_particles``, ``_kinetic``, ``_potential``,
    ``_omega``, ``_angle``, and ``<plane>_particles_past``, ``<plane>_mass_past``,
    ``held_particles``, ``held_mass``, ``retired_particles``, ``retired_mass``;
  - snapshots.h5: positions, radii, materials, intact bonds and the per-particle ``mass``
    (falling back to checkpoint.h5 ``/particles/mass`` matched by ``gid``);
  - bodies.h5: the body vertices of a snapshot's step, drawn faintly in the frames.

Public functions: feed_to_discharge, fragments, size_distribution, rotor_drive, stalk_masses,
throughput, write_report; the command line writes report.md, crusher_summary.json and PNGs:

    /usr/bin/python3 postproc/crusher_report.py RUN_DIR --out REPORT_DIR \\
        [--frames t1,t2,...] [--lengths-mm 5,10,20,50,100,200]

A run that has not discharged yet (no particle past the outlet plane) is reported as such:
the numbers that need a discharge are None (null in the JSON) and report.md says why.
"""

import argparse
import json
import math
import os
import sys

import h5py
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

import matplotlib

matplotlib.use("Agg")  # batch jobs have no display
import matplotlib.pyplot as plt  # noqa: E402

import figures  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import observables  # noqa: E402  (read_timeseries)

# ---------------------------------------------------------------------------------------------
# Constants

#: Feed-to-discharge time of the 9RS-600 crusher test at 1600 rpm, six 1700 mm stalks: "the
#: timing from the beginning of material feeding to the beginning of material discharge from
#: the outlet was obtained by analyzing the video. The average time derived from three tests
#: was 1.14 s" (Zhang et al., corn stalk DEM paper, section "Crushing performance test";
#: shared/paper/corn_stalk_dem.txt of the project workspace).
MEASURED_FEED_TO_DISCHARGE_S = 1.14
#: The paper's own EDEM simulation of that test: "the time from material feeding to
#: discharging was 1.04 s" (same section; the paper states an error of 8.77 %).
PAPER_SIM_FEED_TO_DISCHARGE_S = 1.04
#: Spindle speed of the test, 1600 rpm (same section, "as per GB/T 20788 (2006)").
PAPER_SPINDLE_RPM = 1600.0

#: Crusher geometry, runs/geometry/README.md section 4 (all values assumed there for a
#: 9RS-60-class machine): chamber diameter 600 mm, hammer tip radius 290 mm, chutes over
#: -100 < x < 100 mm, inlet top z = 600 mm, outlet bottom z = -500 mm.
CHAMBER_RADIUS_M = 0.300
HAMMER_TIP_RADIUS_M = 0.290
CHUTE_HALF_WIDTH_M = 0.100
INLET_TOP_Z_M = 0.600
OUTLET_BOTTOM_Z_M = -0.500

#: Default monitor-plane heights, used when neither summary.json nor the run's deck gives
#: them: the outlet plane at the duct's open end (z = -0.5 m) and the inlet plane at the
#: chute's open top (z = 0.6 m), as in runs/crusher/crusher_full.toml's [[planes]]. A fragment
#: whose centroid is below the outlet plane counts as discharged.
DEFAULT_OUTLET_Z_M = OUTLET_BOTTOM_Z_M
DEFAULT_INLET_Z_M = INLET_TOP_Z_M

#: Bits of the snapshots' per-particle ``motion`` (postproc/FORMAT.md): held by the feed (bit 2),
#: retired past the outflow plane (bit 3).
MOTION_HELD = 1 << 2
MOTION_RETIRED = 1 << 3

#: Sieve lengths (mm) of the size distribution by default.
DEFAULT_LENGTHS_MM = (5.0, 10.0, 20.0, 50.0, 100.0, 200.0)

#: Smoothing window of the drive power (s): one rotor revolution at the paper's 1600 rpm,
#: 60 / 1600 = 0.0375 s, which averages out the hammer-passing pulsation (4 pin rows per
#: revolution) and the hammers' potential-energy oscillation over a turn.
DEFAULT_POWER_WINDOW_S = 60.0 / PAPER_SPINDLE_RPM

#: The torque is power / |omega| only where |omega| exceeds this fraction of the run's largest
#: |omega| (the start of the ramp would divide by ~0); NaN elsewhere.
OMEGA_MIN_FRACTION = 0.01

#: Seconds per hour over kilograms per tonne: kg/s x 3.6 = t/h.
KG_PER_S_TO_T_PER_H = 3600.0 / 1000.0

SUMMARY_NAME = "summary.json"
TIMESERIES_NAME = "timeseries.csv"
SNAPSHOTS_NAME = "snapshots.h5"
CHECKPOINT_NAME = "checkpoint.h5"
BODIES_NAME = "bodies.h5"


class MissingInput(KeyError):
    """An input file, dataset, column or key that the requested number needs is missing."""

    def __str__(self):
        return str(self.args[0]) if self.args else "missing input"


# ---------------------------------------------------------------------------------------------
# Small helpers


def _need_file(run_dir, name, what):
    path = os.path.join(os.fspath(run_dir), name)
    if not os.path.isfile(path):
        raise MissingInput(f"{path}: file not found (expected {what})")
    return path


def read_summary(run_dir):
    """summary.json of the run as a dict (MissingInput when absent, ValueError when broken)."""
    path = _need_file(run_dir, SUMMARY_NAME, "the run summary written by 'stalkdem run'")
    with open(path) as f:
        try:
            return json.load(f)
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}: not valid JSON ({err})") from None


def read_timeseries(run_dir):
    """timeseries.csv as {column: float array}, rows sorted by time (repeated times: last kept)."""
    path = _need_file(run_dir, TIMESERIES_NAME, "the time series written by 'stalkdem run'")
    ts = observables.read_timeseries(path)
    t = ts["time"]
    if t.size > 1 and np.any(np.diff(t) <= 0):
        # A restarted run may repeat rows; keep the last row of each time, in time order
        # (np.unique sorts by time; its first index in the reversed array is the last row).
        _, first_in_reversed = np.unique(t[::-1], return_index=True)
        keep = t.size - 1 - first_in_reversed
        ts = {k: v[keep] for k, v in ts.items()}
    ts["__path__"] = path
    return ts


def _column(ts, name, what):
    if name not in ts:
        bodies = sorted({c[: -len("_work_on_particles")] for c in ts
                         if c.endswith("_work_on_particles")})
        raise MissingInput(f"{ts.get('__path__', TIMESERIES_NAME)}: no column '{name}' "
                           f"(expected {what}; bodies found: {bodies or 'none'})")
    return ts[name]


def _get(d, *keys):
    """d[k0][k1]... or None when any level is missing."""
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def deck_length(value):
    """A deck length in m: a number (m) or a string "<number> <m|cm|mm|um>" (as
    src/deck/deck_table.cpp reads them); None when it is neither."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, str):
        return None
    text = value.strip()
    for unit, scale in (("mm", 1e3), ("cm", 1e2), ("um", 1e6), ("\u00b5m", 1e6), ("m", 1.0)):
        if text.endswith(unit):
            try:
                return float(text[: -len(unit)].strip()) / scale
            except ValueError:
                return None
    try:
        return float(text)
    except ValueError:
        return None


def _read_deck(run_dir, summary):
    """The run's deck (summary.json 'deck', relative to the run folder or the working folder)
    parsed as TOML, or None when it cannot be found or read."""
    deck = summary.get("deck") if isinstance(summary, dict) else None
    if not deck:
        return None
    run_dir = os.fspath(run_dir)
    candidates = [deck] if os.path.isabs(deck) else [os.path.join(run_dir, deck), deck,
                                                     os.path.join(run_dir,
                                                                  os.path.basename(deck))]
    for path in candidates:
        if os.path.isfile(path):
            try:
                import tomllib

                with open(path, "rb") as f:
                    return tomllib.load(f)
            except Exception:  # an unreadable deck only costs the names and plane heights
                return None
    return None


def _point_z(entry):
    point = entry.get("point") if isinstance(entry, dict) else None
    if isinstance(point, (list, tuple)) and len(point) == 3:
        return deck_length(point[2])
    return None


def _plane_z(summary, name, default, deck=None):
    """z of a plane: summary.json (planes.<name> or, for 'outflow' / 'feed', that entry; keys
    'z' or 'point'), else the deck's [[planes]] / [outflow] / [feed] point, else default."""
    special = name in ("outflow", "feed")
    entry = _get(summary, name) if special else _get(summary, "planes", name)
    if isinstance(entry, dict):
        if entry.get("z") is not None:
            return float(entry["z"])
        z = _point_z(entry)
        if z is not None:
            return z
    if isinstance(deck, dict):
        if special:
            z = _point_z(deck.get(name))
            if z is not None:
                return z
        else:
            for plane in deck.get("planes") or []:
                if isinstance(plane, dict) and plane.get("name") == name:
                    z = _point_z(plane)
                    if z is not None:
                        return z
    return default


def _finite_or_none(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _rel_percent(value, reference):
    """(value - reference) / reference x 100, signed; None when either is missing."""
    if value is None or reference in (None, 0):
        return None
    return (float(value) - float(reference)) / float(reference) * 100.0


def _jsonable(obj):
    """Numpy scalars/arrays to Python, NaN/inf to None, recursively."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _finite_or_none(obj)
    return obj


# ---------------------------------------------------------------------------------------------
# 1. Feed-to-discharge time


def _first_time_from_series(ts, column):
    """First time at which a 'particles past' column is > 0, or None."""
    if ts is None or column not in ts:
        return None
    idx = np.flatnonzero(ts[column] > 0)
    return float(ts["time"][idx[0]]) if idx.size else None


def feed_to_discharge(run_dir, inlet="inlet", outlet="outlet"):
    """Feed-to-discharge time of the run next to the paper's measured and simulated ones.

    inlet_time / outlet_time: summary.json ``planes.<inlet|outlet>.first_time`` (the first time
    any particle centre was past that monitor plane); when summary.json has no such entry, the
    first time ``<plane>_particles_past`` > 0 in timeseries.csv. feed_to_discharge =
    outlet_time - inlet_time (s), None when either plane has not been reached (a partial
    run). The relative differences are signed, (a - b) / b x 100 (%); the paper's Eq. 1 error
    is their absolute value.

    Returns a dict: inlet_time, outlet_time, feed_to_discharge, measured (1.14 s),
    paper_simulated (1.04 s), diff_vs_measured_percent, diff_vs_paper_percent,
    paper_vs_measured_percent (-8.77 %), sources ({'inlet': ..., 'outlet': ...}), reached
    ({'inlet': bool, 'outlet': bool}), run_time (the run's last time, s).
    """
    summary = read_summary(run_dir)
    ts = None
    try:
        ts = read_timeseries(run_dir)
    except MissingInput:
        pass
    times, sources = {}, {}
    for role, name in (("inlet", inlet), ("outlet", outlet)):
        entry = _get(summary, "planes", name)
        if isinstance(entry, dict) and "first_time" in entry:
            times[role] = _finite_or_none(entry["first_time"])
            sources[role] = f"summary.json planes.{name}.first_time"
        elif ts is not None and f"{name}_particles_past" in ts:
            times[role] = _first_time_from_series(ts, f"{name}_particles_past")
            sources[role] = f"timeseries.csv {name}_particles_past > 0"
        else:
            raise MissingInput(
                f"{os.path.join(os.fspath(run_dir), SUMMARY_NAME)}: no 'planes.{name}.first_time' "
                f"and {TIMESERIES_NAME} has no '{name}_particles_past' column (expected a "
                f"monitor plane named '{name}')")
    t_in, t_out = times["inlet"], times["outlet"]
    ftd = t_out - t_in if (t_in is not None and t_out is not None) else None
    run_time = _finite_or_none(summary.get("time"))
    if run_time is None and ts is not None and ts["time"].size:
        run_time = float(ts["time"][-1])
    return {
        "inlet_time": t_in,
        "outlet_time": t_out,
        "feed_to_discharge": ftd,
        "measured": MEASURED_FEED_TO_DISCHARGE_S,
        "paper_simulated": PAPER_SIM_FEED_TO_DISCHARGE_S,
        "diff_vs_measured_percent": _rel_percent(ftd, MEASURED_FEED_TO_DISCHARGE_S),
        "diff_vs_paper_percent": _rel_percent(ftd, PAPER_SIM_FEED_TO_DISCHARGE_S),
        "paper_vs_measured_percent": _rel_percent(PAPER_SIM_FEED_TO_DISCHARGE_S,
                                                  MEASURED_FEED_TO_DISCHARGE_S),
        "sources": sources,
        "reached": {"inlet": t_in is not None, "outlet": t_out is not None},
        "run_time": run_time,
    }


# ---------------------------------------------------------------------------------------------
# Snapshots


def snapshot_list(run_dir):
    """[(step, time, group name)] of snapshots.h5, sorted by step."""
    path = _need_file(run_dir, SNAPSHOTS_NAME, "the particle snapshots written by 'stalkdem run'")
    with h5py.File(path, "r") as f:
        out = [(int(f[g].attrs["step"]), float(f[g].attrs["time"]), g)
               for g in f if g.startswith("step_")]
    if not out:
        raise MissingInput(f"{path}: no snapshot groups (expected /step_<10-digit step>)")
    return sorted(out)


def _checkpoint_masses(run_dir, ids, snap_where):
    path = os.path.join(os.fspath(run_dir), CHECKPOINT_NAME)
    if not os.path.isfile(path):
        raise MissingInput(
            f"{snap_where} has no 'mass' dataset and {path} does not exist: the particle masses "
            f"are needed (a snapshots.h5 with per-particle 'mass', or checkpoint.h5 "
            f"/particles/mass and /particles/gid); no density-based estimate is made")
    with h5py.File(path, "r") as f:
        for name in ("particles/gid", "particles/mass"):
            if name not in f:
                raise MissingInput(f"{path}: no dataset /{name} (expected the checkpoint layout "
                                   f"of postproc/FORMAT.md)")
        gid = f["particles/gid"][()].astype(np.uint64)
        mass = f["particles/mass"][()].astype(float)
    order = np.argsort(gid, kind="stable")
    gid, mass = gid[order], mass[order]
    pos = np.searchsorted(gid, ids)
    pos = np.clip(pos, 0, max(gid.size - 1, 0))
    found = gid.size > 0
    ok = (gid[pos] == ids) if found else np.zeros(ids.shape, bool)
    if not np.all(ok):
        missing = ids[~ok]
        raise MissingInput(f"{path}: /particles/gid lacks {missing.size} id(s) of {snap_where} "
                           f"(first {int(missing[0])}); cannot take the masses from it")
    return mass[pos], f"{CHECKPOINT_NAME} /particles/mass (matched by gid)"


def read_snapshot(run_dir, step=None, with_bonds=True):
    """One snapshot (the last by default) as a dict of arrays, with particle masses.

    Keys: step, time, name, id, material, radius, position, mass, mass_source, motion (the
    per-particle motion bits, None when the file has none) and, with
    with_bonds, bonds (M x 2 rows into the particle arrays, intact bonds only). The snapshot
    writer (src/io/snapshot_writer.cpp, local_order) writes only bonds whose state is intact,
    so every bond row is an intact bond; should a later writer also store broken bonds with a
    ``bond_state`` dataset (0 = intact, as in checkpoint.h5), the rows with state != 0 are
    dropped here.
    """
    snaps = snapshot_list(run_dir)
    path = os.path.join(os.fspath(run_dir), SNAPSHOTS_NAME)
    if step is None:
        s = snaps[-1]
    else:
        match = [x for x in snaps if x[0] == int(step)]
        if not match:
            raise MissingInput(f"{path}: no snapshot of step {step} "
                               f"(steps {snaps[0][0]}..{snaps[-1][0]})")
        s = match[0]
    need = ["id", "material", "radius", "position"]
    if with_bonds:
        need.append("bond_connectivity")
    with h5py.File(path, "r") as f:
        g = f[s[2]]
        where = f"{path} /{s[2]}"
        for name in need:
            if name not in g:
                raise MissingInput(f"{where}: no dataset '{name}' (expected the layout of "
                                   f"postproc/FORMAT.md)")
        out = {"step": s[0], "time": s[1], "name": s[2],
               "id": g["id"][()].astype(np.uint64),
               "material": g["material"][()].astype(np.int64),
               "radius": g["radius"][()].astype(float),
               "position": np.asarray(g["position"][()], dtype=float).reshape(-1, 3)}
        if with_bonds:
            bonds = np.asarray(g["bond_connectivity"][()], dtype=np.int64).reshape(-1, 2)
            if "bond_state" in g:
                bonds = bonds[np.asarray(g["bond_state"][()]).ravel() == 0]
            out["bonds"] = bonds
        out["motion"] = g["motion"][()].astype(np.int64) if "motion" in g else None
        if "mass" in g:
            out["mass"] = g["mass"][()].astype(float)
            out["mass_source"] = f"{SNAPSHOTS_NAME} mass"
        stored_names = None
        for holder in (g, f):
            if "material_names" in holder.attrs:
                stored_names = [observables._text(v)
                                for v in np.atleast_1d(holder.attrs["material_names"])]
                break
        out["material_names"] = stored_names
    if "mass" not in out:
        out["mass"], out["mass_source"] = _checkpoint_masses(run_dir, out["id"], where)
    n = out["id"].size
    for name in ("material", "radius", "mass"):
        if out[name].size != n:
            raise ValueError(f"{where}: '{name}' has {out[name].size} rows, 'id' has {n}")
    if out["position"].shape[0] != n:
        raise ValueError(f"{where}: 'position' has {out['position'].shape[0]} rows, 'id' has {n}")
    if with_bonds and out["bonds"].size and (out["bonds"].min() < 0 or out["bonds"].max() >= n):
        raise ValueError(f"{where}: bond_connectivity refers to rows outside 0..{n - 1}")
    return out


def _deck_material_names(run_dir, summary):
    """[[materials]] names of the run's deck in order, or None when not readable."""
    deck = _read_deck(run_dir, summary)
    mats = deck.get("materials") if isinstance(deck, dict) else None
    try:
        return [str(m["name"]) for m in mats] if mats else None
    except (TypeError, KeyError):
        return None


# ---------------------------------------------------------------------------------------------
# 2. Fragments


def fragments(run_dir, step=None, outlet_z=None, material_names=None):
    """Fragments (particles connected by intact bonds) of a snapshot (the last by default).

    Connected components of the intact-bond graph (scipy.sparse.csgraph.connected_components,
    undirected). Per fragment: particles, mass (kg, sum of the particle masses), length (m) =
    extent of the particle centres along their first principal axis (PCA: largest singular
    vector of the centred coordinates) + one particle diameter (twice the fragment's mean
    radius; a single particle is one diameter long), centroid (mass-weighted, m), discharged
    (centroid z below the outlet plane), materials ({name: mass fraction}).

    outlet_z: the discharge plane height (m); default summary.json's outlet plane z ('z' or
    'point' of planes.outlet), else the deck's [[planes]] entry named 'outlet', else -0.5 m
    (the outlet duct's open end). material_names: a list
    in deck order or {index: name}; default a 'material_names' attribute of the file, else
    the deck's [[materials]] names, else 'material_<index>'.

    Returns a dict: step, time, outlet_z, particles, bonds, total_mass, mass_source,
    fragments (list of dicts sorted by mass, largest first, each with 'index' = its rank),
    and the per-particle arrays label (fragment index), position, radius for plotting.
    """
    try:
        summary = read_summary(run_dir)
    except MissingInput:
        summary = {}
    if outlet_z is None:
        outlet_z = _plane_z(summary, "outlet", DEFAULT_OUTLET_Z_M, _read_deck(run_dir, summary))
    snap = read_snapshot(run_dir, step)
    n = snap["id"].size
    names = material_names if material_names is not None else snap["material_names"]
    if names is None:
        names = _deck_material_names(run_dir, summary)
    if isinstance(names, dict):
        lookup = {int(k): str(v) for k, v in names.items()}
    else:
        lookup = {i: str(v) for i, v in enumerate(names or [])}

    bonds = snap["bonds"]
    graph = coo_matrix((np.ones(len(bonds)), (bonds[:, 0], bonds[:, 1])), shape=(n, n))
    n_comp, comp = connected_components(graph, directed=False) if n else (0, np.zeros(0, int))
    mass, pos, rad, mat = snap["mass"], snap["position"], snap["radius"], snap["material"]
    comp_mass = np.bincount(comp, weights=mass, minlength=n_comp)
    # Fragment index = rank by mass (largest first; ties by lowest component id: deterministic).
    rank_order = np.lexsort((np.arange(n_comp), -comp_mass))
    rank_of = np.empty(n_comp, dtype=np.int64)
    rank_of[rank_order] = np.arange(n_comp)
    label = rank_of[comp]

    order = np.argsort(label, kind="stable")
    starts = np.searchsorted(label[order], np.arange(n_comp))
    ends = np.append(starts[1:], n)
    frags = []
    for k in range(n_comp):
        rows = order[starts[k]:ends[k]]
        if rows.size == 1:  # the common case after crushing: no PCA, no loops
            i = int(rows[0])
            c = pos[i]
            frags.append({
                "index": k, "particles": 1, "mass": float(mass[i]),
                "length": 2.0 * float(rad[i]), "centroid": [float(c[0]), float(c[1]), float(c[2])],
                "discharged": bool(c[2] < outlet_z),
                "materials": {lookup.get(int(mat[i]), f"material_{int(mat[i])}"): 1.0}})
            continue
        m = mass[rows]
        mtot = float(m.sum())
        x = pos[rows]
        if mtot > 0:
            centroid = (m[:, None] * x).sum(axis=0) / mtot
        else:
            centroid = x.mean(axis=0)
        diameter = 2.0 * float(rad[rows].mean())
        if rows.size > 1:
            xc = x - x.mean(axis=0)
            _, _, vt = np.linalg.svd(xc, full_matrices=False)
            proj = xc @ vt[0]
            extent = float(proj.max() - proj.min())
        else:
            extent = 0.0
        mat_mass = {}
        for mi in np.unique(mat[rows]):
            name = lookup.get(int(mi), f"material_{int(mi)}")
            mat_mass[name] = float(m[mat[rows] == mi].sum())
        frags.append({
            "index": k,
            "particles": int(rows.size),
            "mass": mtot,
            "length": extent + diameter,
            "centroid": [float(c) for c in centroid],
            "discharged": bool(centroid[2] < outlet_z),
            "materials": {nm: (v / mtot if mtot > 0 else 0.0) for nm, v in mat_mass.items()},
        })
    return {
        "step": snap["step"],
        "time": snap["time"],
        "outlet_z": float(outlet_z),
        "particles": int(n),
        "bonds": int(len(bonds)),
        "total_mass": float(mass.sum()),
        "mass_source": snap["mass_source"],
        "fragments": frags,
        "label": label,
        "position": pos,
        "radius": rad,
    }


# ---------------------------------------------------------------------------------------------
# 3. Size distribution


def _distribution(lengths_m, masses, sieves_mm):
    lengths_mm = np.asarray(lengths_m, dtype=float) * 1e3
    masses = np.asarray(masses, dtype=float)
    keep = masses > 0
    lengths_mm, masses = lengths_mm[keep], masses[keep]
    total = float(masses.sum())
    out = {"fragments": int(keep.sum()), "mass": total}
    if total <= 0:
        out.update({"passing": [None] * len(sieves_mm), "d10_mm": None, "d50_mm": None,
                    "d90_mm": None})
        return out
    # Passing L: fragments no longer than L (relative tolerance against rounding of L in mm).
    out["passing"] = [float(masses[lengths_mm <= L * (1 + 1e-9)].sum() / total)
                      for L in sieves_mm]
    uniq, inv = np.unique(lengths_mm, return_inverse=True)
    cum = np.cumsum(np.bincount(inv, weights=masses)) / total
    for p, key in ((0.1, "d10_mm"), (0.5, "d50_mm"), (0.9, "d90_mm")):
        out[key] = float(np.interp(p, cum, uniq))
    return out


def size_distribution(frags, lengths_mm=DEFAULT_LENGTHS_MM):
    """Mass-weighted cumulative fraction passing each length, with d10/d50/d90.

    frags: the dict returned by fragments() or its 'fragments' list. For each length L (mm) the
    passing fraction is the mass of fragments with length <= L over the total mass. The
    cumulative curve is the points (L_k, F_k) over the distinct fragment lengths L_k (sorted),
    F_k the mass fraction of fragments no longer than L_k; d_p is that curve linearly
    interpolated at F = p (p = 0.1, 0.5, 0.9), and the smallest length when p <= F_0.

    Returns {'lengths_mm': [...], 'all': {...}, 'discharged': {...}} where each part holds
    passing (fractions), d10_mm, d50_mm, d90_mm, fragments (count with mass > 0), particles
    and mass (kg); the 'discharged' part uses only fragments flagged discharged (its values
    are None when nothing is discharged).
    """
    lst = frags["fragments"] if isinstance(frags, dict) else list(frags)
    sieves = [float(v) for v in lengths_mm]
    out = {"lengths_mm": sieves}
    for part, sel in (("all", lst), ("discharged", [f for f in lst if f.get("discharged")])):
        d = _distribution([f["length"] for f in sel], [f["mass"] for f in sel], sieves)
        d["particles"] = int(sum(f["particles"] for f in sel))
        out[part] = d
    return out


# ---------------------------------------------------------------------------------------------
# 4. Rotor drive


def windowed_rate(t, e, window):
    """Rate of e(t): (e(t + w/2) - e(t - w/2)) / w with e linearly interpolated.

    This is the boxcar (moving) average over the window w of the instantaneous rate, exact for
    a linear e; near the ends the window is cut at the first and last sample. w <= 0 gives
    central differences (numpy.gradient).
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    if t.size < 2:
        return np.full(t.shape, np.nan)
    if window is None or window <= 0:
        return np.gradient(e, t)
    a = np.clip(t - 0.5 * window, t[0], t[-1])
    b = np.clip(t + 0.5 * window, t[0], t[-1])
    return (np.interp(b, t, e) - np.interp(a, t, e)) / (b - a)


def rotor_drive(run_dir, rotor="rotor", hammer_prefix="hammer", window_s=DEFAULT_POWER_WINDOW_S,
                period=None, timeseries=None, inlet="inlet", include_hammer_energy=False):
    """Power and torque the rotor's drive supplies, from timeseries.csv.

    Drive energy E(t) = sum over the moving bodies (the rotor and every body whose name starts
    with hammer_prefix) of <body>_work_on_particles + sum over the hammers of <hammer>_kinetic +
    <hammer>_potential: the rotor's prescribed motion supplies, through the pins, both the work
    the hammers do on the stalks and the hammers' own mechanical energy. Fixed bodies (e.g. the
    chamber) do no work and are not included; the rotor's own kinetic energy (from its given
    inertia, prescribed) is left out too: it is the motor's spin-up, not crushing, and constant
    after the ramp. Hammers fixed to the rotor (no hammer columns) give E = rotor work only.

    power(t) = dE/dt smoothed by windowed_rate over window_s (default one revolution at
    1600 rpm, 0.0375 s); torque(t) = power / |rotor_omega| where |omega| > 1 % of its maximum
    (NaN elsewhere), i.e. the drive torque about the rotation direction.

    Crushing period: ``period`` = (t0, t1) when given, else from the first release of a held
    particle (the held_particles column drops; without a feed, the first time of the inlet
    plane named ``inlet``, feed_to_discharge; if unknown, the first time E departs from its
    initial value) to the end of the series. Over it: drive_energy = E(t1) - E(t0) (J),
    mean_power = that / (t1 - t0) (W, exact mean of the unsmoothed power), mean_torque =
    drive energy / |rotor angle turned| (N m, the work-averaged torque; the angle from
    <rotor>_angle, else the integral of |omega|). total_drive_energy = E(end) - E(start) over
    the whole run (includes the hammers' spin-up during the ramp).

    Returns a dict with arrays time, energy, power, torque, omega and scalars window_s, bodies,
    hammers, period, drive_energy, mean_power, mean_torque, total_drive_energy,
    work_on_particles (sum of the moving bodies' work at the end, J).
    """
    ts = timeseries if timeseries is not None else read_timeseries(run_dir)
    t = ts["time"]
    rotor_work = _column(ts, f"{rotor}_work_on_particles",
                         f"the per-body columns of the rotor body '{rotor}'")
    omega = _column(ts, f"{rotor}_omega", "the rotor's angular velocity column")
    hammers = sorted({c[: -len("_work_on_particles")] for c in ts
                      if c.endswith("_work_on_particles") and c.startswith(hammer_prefix)})
    work = rotor_work.copy()
    energy = rotor_work.copy()
    for h in hammers:
        w = _column(ts, f"{h}_work_on_particles", "hammer columns")
        work = work + w
        energy = energy + w
        if include_hammer_energy:
            # The free hammers swing on their pins after the spin-up and trade kinetic energy
            # with the rotor (tens of kW back and forth, no net work over a swing): left out
            # by default, the power is what goes into the stalk.
            energy = energy + _column(ts, f"{h}_kinetic", "hammer columns") + \
                _column(ts, f"{h}_potential", "hammer columns")
    power = windowed_rate(t, energy, window_s)
    abs_omega = np.abs(omega)
    omax = float(abs_omega.max()) if abs_omega.size else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        torque = np.where(abs_omega > OMEGA_MIN_FRACTION * omax, power / abs_omega, np.nan)
    if omax == 0.0:
        torque = np.full(t.shape, np.nan)

    out = {"time": t, "energy": energy, "power": power, "torque": torque, "omega": omega,
           "window_s": float(window_s) if window_s else 0.0, "rotor": rotor, "hammers": hammers,
           "bodies": [rotor] + hammers}
    if t.size < 2:
        out.update({"period": None, "drive_energy": None, "mean_power": None,
                    "mean_torque": None, "total_drive_energy": None,
                    "work_on_particles": float(work[-1]) if work.size else None,
                    "period_source": "too few rows"})
        return out
    if period is not None:
        t0, t1 = float(period[0]), float(period[1])
        source = "given"
    else:
        t0 = None
        # The crushing starts when the feed releases its first particle into the chamber; the
        # rotor's spin-up before that (hammer kinetic energy) is not crushing work.
        held = ts.get("held_particles")
        if held is not None and held.size and np.any(held < held[0]):
            first = int(np.flatnonzero(held < held[0])[0])
            t0 = float(t[max(first - 1, 0)])
            source = "first release by the feed to the end of the run"
        if t0 is None:
            try:
                t0 = feed_to_discharge(run_dir, inlet=inlet)["inlet_time"]
                source = "inlet plane first time to the end of the run"
            except (MissingInput, ValueError):
                pass
        if t0 is None:
            moved = np.flatnonzero(np.abs(energy - energy[0]) > 0)
            t0 = float(t[max(moved[0] - 1, 0)]) if moved.size else float(t[0])
            source = "first change of the drive energy to the end of the run"
        t1 = float(t[-1])
    t0 = min(max(t0, float(t[0])), float(t[-1]))
    t1 = min(max(t1, t0), float(t[-1]))
    e0, e1 = np.interp([t0, t1], t, energy)
    drive_energy = float(e1 - e0)
    mean_power = drive_energy / (t1 - t0) if t1 > t0 else None
    angle_col = f"{rotor}_angle"
    if angle_col in ts:
        a0, a1 = np.interp([t0, t1], t, ts[angle_col])
        turned = abs(float(a1 - a0))
    else:
        sel = (t >= t0) & (t <= t1)
        turned = float(np.trapz(abs_omega[sel], t[sel])) if sel.sum() > 1 else 0.0
    out.update({
        "period": [t0, t1],
        "period_source": source,
        "drive_energy": drive_energy,
        "mean_power": mean_power,
        "mean_torque": drive_energy / turned if turned > 0 else None,
        "rotor_angle_turned": turned,
        "total_drive_energy": float(energy[-1] - energy[0]),
        "work_on_particles": float(work[-1]),
    })
    return out


def stalk_masses(run_dir, outlet="outlet", timeseries=None):
    """Stalk mass (kg): total, held by the feed rollers, fed into the chamber, discharged.

    total = sum of the particle masses of the first snapshot (all particles exist at t = 0);
    held = summary.json feed.held_mass, else the last timeseries held_mass, else the mass of
    the last snapshot's particles with the 'held' motion bit, else 0 (noted);
    fed = total - held; discharged = summary.json outflow.retired_mass, else
    planes.<outlet>.mass_past, else the last timeseries retired_mass / <outlet>_mass_past, else
    None. Returns a dict with those and their sources, plus 'notes' (list of str).
    """
    summary = read_summary(run_dir)
    ts = timeseries
    if ts is None:
        try:
            ts = read_timeseries(run_dir)
        except MissingInput:
            ts = None
    first = snapshot_list(run_dir)[0]
    snap = read_snapshot(run_dir, first[0], with_bonds=False)
    total = float(snap["mass"].sum())
    notes = []
    held = _get(summary, "feed", "held_mass")
    held_src = "summary.json feed.held_mass"
    if held is None and ts is not None and "held_mass" in ts and ts["held_mass"].size:
        held, held_src = float(ts["held_mass"][-1]), "timeseries.csv held_mass (last row)"
    if held is None:
        last = snapshot_list(run_dir)[-1]
        snap_last = read_snapshot(run_dir, last[0], with_bonds=False)
        if snap_last["motion"] is not None:
            held_rows = (snap_last["motion"] & MOTION_HELD) != 0
            held = float(snap_last["mass"][held_rows].sum())
            held_src = f"{SNAPSHOTS_NAME} motion bit 2 (held) of step {last[0]}"
    if held is None:
        held, held_src = 0.0, "none (no feed hold data: all stalk mass counted as fed)"
        notes.append("summary.json has no feed.held_mass and timeseries.csv no held_mass: all "
                     "stalk mass is counted as fed into the chamber.")
    discharged, dis_src = None, None
    for keys, src in ((("outflow", "retired_mass"), "summary.json outflow.retired_mass"),
                      (("planes", outlet, "mass_past"), f"summary.json planes.{outlet}.mass_past")):
        v = _get(summary, *keys)
        if v is not None:
            discharged, dis_src = float(v), src
            break
    if discharged is None and ts is not None:
        for col in ("retired_mass", f"{outlet}_mass_past"):
            if col in ts and ts[col].size:
                discharged, dis_src = float(ts[col][-1]), f"timeseries.csv {col} (last row)"
                break
    return {"total": total, "total_source": f"{snap['mass_source']} of step {first[0]}",
            "held": float(held), "held_source": held_src, "fed": total - float(held),
            "discharged": discharged, "discharged_source": dis_src, "notes": notes}


def specific_energy(drive, masses):
    """Drive energy over the crushing period per kg fed and per kg discharged (J/kg)."""
    e = drive.get("drive_energy")
    fed, dis = masses.get("fed"), masses.get("discharged")
    return {
        "per_kg_fed": e / fed if (e is not None and fed) else None,
        "per_kg_discharged": e / dis if (e is not None and dis) else None,
        "total_per_kg_fed": (drive["total_drive_energy"] / fed
                             if (drive.get("total_drive_energy") is not None and fed) else None),
    }


# ---------------------------------------------------------------------------------------------
# 5. Throughput


def throughput(run_dir, outlet="outlet", timeseries=None):
    """Discharged mass against time and the mean mass flow over the discharge period.

    Discharged mass: timeseries.csv ``retired_mass`` (mass past the outflow plane), else
    ``<outlet>_mass_past``. The discharge period runs from the last sample before the
    discharged mass first is > 0 (the discharge began after it) to the first sample at its
    final value (the run's end while it still grows:
    'still_discharging'); mean_rate = final mass / period (kg/s, and t/h = kg/s x 3.6). Also
    rate_10_90: 80 % of the final mass over the time between 10 % and 90 % of it passed
    (linear interpolation), which ignores the slow first and last pieces.

    Returns a dict: time, mass (arrays), column, discharged (bool), final_mass, first_time,
    end_time, still_discharging, mean_rate_kg_s, mean_rate_t_h, rate_10_90_kg_s,
    rate_10_90_t_h. Raises MissingInput when neither column exists.
    """
    ts = timeseries if timeseries is not None else read_timeseries(run_dir)
    col = next((c for c in ("retired_mass", f"{outlet}_mass_past") if c in ts), None)
    if col is None:
        raise MissingInput(f"{ts.get('__path__', TIMESERIES_NAME)}: no column 'retired_mass' or "
                           f"'{outlet}_mass_past' (expected the discharged mass against time)")
    t, m = ts["time"], ts[col]
    out = {"time": t, "mass": m, "column": col, "discharged": bool(m.size and m.max() > 0),
           "final_mass": float(m[-1]) if m.size else 0.0, "first_time": None, "end_time": None,
           "still_discharging": None, "mean_rate_kg_s": None, "mean_rate_t_h": None,
           "rate_10_90_kg_s": None, "rate_10_90_t_h": None}
    if not out["discharged"]:
        return out
    final = float(m[-1])
    # The discharge began after the last sample with nothing discharged (the sample before
    # the first positive one); it ends at the first sample that holds the final mass.
    i0 = max(int(np.flatnonzero(m > 0)[0]) - 1, 0)
    i1 = int(np.flatnonzero(m >= final)[0])
    t_first, t_end = float(t[i0]), float(t[i1])
    out.update({"first_time": t_first, "end_time": t_end,
                "still_discharging": bool(i1 == m.size - 1 and (m.size < 2 or m[-2] < final))})
    if t_end > t_first:
        rate = final / (t_end - t_first)
        out["mean_rate_kg_s"], out["mean_rate_t_h"] = rate, rate * KG_PER_S_TO_T_PER_H
    # m is cumulative (non-decreasing); np.maximum.accumulate guards against round-off dips.
    mono = np.maximum.accumulate(m)
    t10 = _first_crossing(t, mono, 0.1 * final)
    t90 = _first_crossing(t, mono, 0.9 * final)
    if t10 is not None and t90 is not None and t90 > t10:
        rate = 0.8 * final / (t90 - t10)
        out["rate_10_90_kg_s"], out["rate_10_90_t_h"] = rate, rate * KG_PER_S_TO_T_PER_H
    return out


def _first_crossing(t, m, level):
    """First time a non-decreasing m(t) reaches level (linear between samples), or None."""
    idx = np.flatnonzero(m >= level)
    if not idx.size:
        return None
    i = int(idx[0])
    if i == 0 or m[i] == m[i - 1]:
        return float(t[i])
    return float(t[i - 1] + (level - m[i - 1]) / (m[i] - m[i - 1]) * (t[i] - t[i - 1]))


# ---------------------------------------------------------------------------------------------
# 6. Plots


def _plot_drive(out_dir, drive, crush_period):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    t = drive["time"]
    a1.plot(t, drive["power"] * 1e-3, lw=1.0)
    a1.set_ylabel("drive power (kW)")
    a1.ticklabel_format(axis="y", useOffset=False)
    a2.plot(t, drive["torque"], lw=1.0, color="tab:red")
    a2.set_ylabel("drive torque (N m)")
    a2.set_xlabel("time (s)")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
        if crush_period:
            ax.axvspan(crush_period[0], crush_period[1], color="0.9", zorder=0)
    a1.set_title(f"rotor drive ({', '.join(drive['bodies'][:1])} + {len(drive['hammers'])} "
                 f"hammers), {drive['window_s'] * 1e3:.3g} ms window")
    fig.tight_layout()
    path = os.path.join(out_dir, "drive_torque_power.png")
    figures.save(fig, path, dpi=100)
    return path


def _plot_throughput(out_dir, thr):
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(thr["time"], np.asarray(thr["mass"]) * 1e3, lw=1.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"discharged mass (g) [{thr['column']}]")
    ax.grid(True, alpha=0.3)
    if thr["first_time"] is not None:
        ax.axvline(thr["first_time"], color="k", ls=":", lw=0.8, label="first discharge")
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(out_dir, "discharged_mass.png")
    figures.save(fig, path, dpi=100)
    return path


def _plot_sizes(out_dir, frags):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    lst = frags["fragments"]
    for label, sel in (("all material", lst),
                       ("discharged", [f for f in lst if f["discharged"]])):
        m = np.array([f["mass"] for f in sel], dtype=float)
        if m.sum() <= 0:
            continue
        L = np.array([f["length"] for f in sel]) * 1e3
        o = np.argsort(L, kind="stable")
        ax.step(L[o], np.cumsum(m[o]) / m.sum() * 100.0, where="post", label=label)
    ax.set_xscale("log")
    ax.set_xlabel("fragment length (mm)")
    ax.set_ylabel("cumulative mass passing (%)")
    ax.set_ylim(0, 101)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"fragment sizes at t = {frags['time']:.4g} s (step {frags['step']})")
    fig.tight_layout()
    path = os.path.join(out_dir, "size_distribution.png")
    figures.save(fig, path, dpi=100)
    return path


def _body_vertices(run_dir, step, time):
    """{body name: its vertices (k, 3)} at the bodies.h5 step nearest the snapshot, or None."""
    path = os.path.join(os.fspath(run_dir), BODIES_NAME)
    if not os.path.isfile(path):
        return None
    with h5py.File(path, "r") as f:
        groups = [g for g in f if g.startswith("step_")]
        if not groups:
            return None
        name = f"step_{int(step):010d}"
        if name not in f:
            name = min(groups, key=lambda g: abs(float(f[g].attrs.get("time", 0.0)) - time))
        return {k: np.asarray(b["vertices"][()]).reshape(-1, 3) for k, b in f[name].items()
                if isinstance(b, h5py.Group) and "vertices" in b}


#: A body whose vertices span less than this in z is drawn as a horizontal plate (e.g. the
#: chute's lid, runs/geometry/fixtures.toml inlet_lid_z): its few vertices would be invisible
#: as points.
PLATE_Z_SPAN_M = 1e-3


def _draw_bodies(ax, bodies):
    """Every body's vertices as faint points, the horizontal plates among them as lines."""
    pts = np.concatenate(list(bodies.values())) if bodies else np.zeros((0, 3))
    if len(pts):
        ax.plot(pts[:, 0], pts[:, 2], ",", color="0.6", alpha=0.25)
    for name, v in sorted(bodies.items()):
        if len(v) and np.ptp(v[:, 2]) < PLATE_Z_SPAN_M and np.ptp(v[:, 0]) > 0.0:
            z = float(v[:, 2].mean())
            ax.plot([v[:, 0].min(), v[:, 0].max()], [z, z], "k-", lw=2.0)
            ax.text(v[:, 0].max(), z, f" {name}", fontsize=7, va="bottom")


def _draw_geometry(ax, planes):
    """Chamber arcs (outside the chute openings), hammer tip circle, chutes, monitor planes."""
    r, w = CHAMBER_RADIUS_M, CHUTE_HALF_WIDTH_M
    edge = math.acos(w / r)  # angle of the chute walls' meeting points with the cylinder
    for lo, hi in ((-edge, edge), (math.pi - edge, math.pi + edge)):
        a = np.linspace(lo, hi, 120)
        ax.plot(r * np.cos(a), r * np.sin(a), "k-", lw=1.0)
    a = np.linspace(0, 2 * math.pi, 200)
    ax.plot(HAMMER_TIP_RADIUS_M * np.cos(a), HAMMER_TIP_RADIUS_M * np.sin(a), color="tab:blue",
            ls="--", lw=0.7, label="hammer tips r = 0.29 m")
    zc = math.sqrt(r * r - w * w)
    for x in (-w, w):
        ax.plot([x, x], [zc, INLET_TOP_Z_M], "k-", lw=1.0)
        ax.plot([x, x], [-zc, OUTLET_BOTTOM_Z_M], "k-", lw=1.0)
    for name, z, colour in planes:
        ax.plot([-1.6 * w, 1.6 * w], [z, z], color=colour, ls=":", lw=1.0)
        ax.text(1.65 * w, z, name, fontsize=7, va="center", color=colour)


def _plot_frame(out_dir, run_dir, frags, planes, n_colours=10):
    fig, ax = plt.subplots(figsize=(6, 6))
    _draw_bodies(ax, _body_vertices(run_dir, frags["step"], frags["time"]) or {})
    pos, label = frags["position"], frags["label"]
    sizes = np.array([f["particles"] for f in frags["fragments"]], dtype=int)
    # Marker area (points^2) of a particle diameter at the plot's scale (6 in over ~1.2 m).
    pts_per_m = 6.0 * 72.0 / 1.2
    s = np.clip((2.0 * frags["radius"] * pts_per_m) ** 2, 0.5, None)
    # One scatter for every particle outside the largest fragments (singles grey, the other
    # fragments a colour of tab20b by fragment index), then one per largest fragment (legend).
    big = [f["index"] for f in frags["fragments"] if f["particles"] > 1]
    top = big[:n_colours]
    others = np.asarray(plt.get_cmap("tab20b").colors)
    colour = others[label % len(others)] if label.size else np.zeros((0, 3))
    colour[sizes[label] == 1] = (0.7, 0.7, 0.7)
    rest = ~np.isin(label, top)
    ax.scatter(pos[rest, 0], pos[rest, 2], s=s[rest], c=colour[rest], lw=0)
    ax.scatter([], [], s=4, color=(0.7, 0.7, 0.7), label="single particles")
    tab10 = plt.get_cmap("tab10").colors
    for rank, k in enumerate(top):
        sel = label == k
        f = frags["fragments"][k]
        ax.scatter(pos[sel, 0], pos[sel, 2], s=s[sel], color=tab10[rank % len(tab10)], lw=0,
                   label=f"{f['length'] * 1e3:.0f} mm, {f['mass'] * 1e3:.3g} g")
    _draw_geometry(ax, planes)
    ax.set_aspect("equal")
    # The machine's outline, widened to every particle (stalks may stick out of the chute's top
    # or lie retired below the duct), with a small margin.
    lo = np.array([-CHAMBER_RADIUS_M - 0.12, OUTLET_BOTTOM_Z_M - 0.1])
    hi = np.array([CHAMBER_RADIUS_M + 0.12, INLET_TOP_Z_M + 0.05])
    if len(pos):
        lo = np.minimum(lo, pos[:, [0, 2]].min(axis=0) - 0.02)
        hi = np.maximum(hi, pos[:, [0, 2]].max(axis=0) + 0.02)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"t = {frags['time']:.4g} s, step {frags['step']}: {len(big)} bonded fragments, "
                 f"{int((sizes == 1).sum())} single particles", fontsize=9)
    ax.legend(fontsize=6, loc="upper left", markerscale=3, framealpha=0.7)
    fig.tight_layout()
    path = os.path.join(out_dir, f"frame_{frags['step']:010d}.png")
    figures.save(fig, path, dpi=100)
    return path


def choose_frames(snaps, times=None, count=4):
    """Snapshot steps for the frames: nearest to each time given, else `count` evenly spaced."""
    if not snaps:
        return []
    if times:
        steps = [min(snaps, key=lambda s: abs(s[1] - float(t)))[0] for t in times]
    else:
        idx = np.unique(np.linspace(0, len(snaps) - 1, min(count, len(snaps))).round().astype(int))
        steps = [snaps[i][0] for i in idx]
    return sorted(set(steps))


# ---------------------------------------------------------------------------------------------
# 7. Report


def _fmt(value, digits=4, unit=""):
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return f"{int(value)}{unit}"
    v = float(value)
    if not math.isfinite(v):
        return "-"
    return f"{v:.{digits}g}{unit}"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return lines


def _attempt(section, errors, fn, *args, **kwargs):
    """Run one part of the report; a missing input is recorded (and printed) instead of fatal."""
    try:
        return fn(*args, **kwargs)
    except MissingInput as err:
        errors.append(f"{section}: {err}")
        print(f"crusher_report: {section}: {err}", file=sys.stderr)
        return None


def write_report(run_dir, out_dir, frames=None, lengths_mm=DEFAULT_LENGTHS_MM, inlet="inlet",
                 outlet="outlet", window_s=DEFAULT_POWER_WINDOW_S, n_frames=4,
                 material_names=None):
    """Write report.md, crusher_summary.json and the PNGs into out_dir; return the summary dict.

    summary.json must exist (MissingInput otherwise). Every other part (timeseries, snapshots,
    planes) that is missing is listed under 'missing_inputs' in the JSON and the report, the
    rest is still written. A run without any particle past the outlet plane is reported as a
    partial run ('discharged': false, 'notes').
    """
    os.makedirs(out_dir, exist_ok=True)
    summary = read_summary(run_dir)
    errors, notes, plots = [], [], []
    ts = _attempt("timeseries", errors, read_timeseries, run_dir)
    ftd = _attempt("feed-to-discharge", errors, feed_to_discharge, run_dir, inlet, outlet)
    run_time = _finite_or_none(summary.get("time"))
    if ftd is not None:
        if ftd["inlet_time"] is None:
            notes.append(f"No particle has reached the inlet plane '{inlet}' yet "
                         f"(run time {_fmt(run_time)} s).")
        if ftd["outlet_time"] is None:
            notes.append(f"**Partial run: not discharged yet.** No particle has passed the outlet "
                         f"plane '{outlet}' by the end of this run (t = {_fmt(run_time)} s), so "
                         f"the feed-to-discharge time, the throughput and the energy per kg "
                         f"discharged are not available.")
    deck = _read_deck(run_dir, summary)
    outlet_z = _plane_z(summary, outlet, DEFAULT_OUTLET_Z_M, deck)
    inlet_z = _plane_z(summary, inlet, DEFAULT_INLET_Z_M, deck)
    outflow_z = _plane_z(summary, "outflow", None, deck)
    feed_z = _plane_z(summary, "feed", None, deck)

    drive = None
    if ts is not None:
        drive = _attempt("rotor drive", errors, rotor_drive, run_dir, window_s=window_s,
                         timeseries=ts, inlet=inlet)
    masses = _attempt("stalk masses", errors, stalk_masses, run_dir, outlet, timeseries=ts)
    if masses:
        notes += masses["notes"]
    spec = specific_energy(drive, masses) if (drive and masses) else None
    thr = _attempt("throughput", errors, throughput, run_dir, outlet, timeseries=ts) \
        if ts is not None else None
    frags = _attempt("fragments", errors, fragments, run_dir, None, outlet_z, material_names)
    sizes = size_distribution(frags, lengths_mm) if frags else None

    if drive is not None and drive["time"].size > 1:
        plots.append(_plot_drive(out_dir, drive, drive["period"]))
    if thr is not None:
        plots.append(_plot_throughput(out_dir, thr))
    if frags is not None:
        plots.append(_plot_sizes(out_dir, frags))
    frame_paths = []
    snaps = _attempt("frames", errors, snapshot_list, run_dir) if frags is not None else None
    planes = [(inlet, inlet_z, "tab:green"), (outlet, outlet_z, "tab:purple")]
    if outflow_z is not None:
        planes.append(("outflow", outflow_z, "tab:brown"))
    if feed_z is not None:
        planes.append(("feed", feed_z, "tab:orange"))
    for step in choose_frames(snaps or [], frames, n_frames):
        fr = frags if step == frags["step"] else _attempt(
            "frames", errors, fragments, run_dir, step, outlet_z, material_names)
        if fr is not None:
            frame_paths.append(_plot_frame(out_dir, run_dir, fr, planes))

    # ---------------- report.md
    L = ["# Crusher run report", "", f"Run folder: `{os.path.basename(os.path.normpath(run_dir))}`"
         f" (deck `{summary.get('deck', '?')}`).", ""]
    if notes:
        L += [f"> {n}" for n in notes] + [""]
    L += ["## Feed-to-discharge time", ""]
    if ftd is not None:
        L += _table(["", "time (s)", "vs measured (%)", "vs paper sim. (%)"], [
            ["stalkdem", _fmt(ftd["feed_to_discharge"]), _fmt(ftd["diff_vs_measured_percent"], 3),
             _fmt(ftd["diff_vs_paper_percent"], 3)],
            ["measured (paper, video, mean of 3 tests)", _fmt(ftd["measured"]), "0", "-"],
            ["paper EDEM simulation", _fmt(ftd["paper_simulated"]),
             _fmt(ftd["paper_vs_measured_percent"], 3), "0"],
        ])
        L += ["", f"Inlet plane `{inlet}` first reached at {_fmt(ftd['inlet_time'])} s "
              f"({ftd['sources']['inlet']}); outlet plane `{outlet}` at "
              f"{_fmt(ftd['outlet_time'])} s ({ftd['sources']['outlet']}). Differences are "
              f"signed, (a - b) / b x 100; the paper states |1.04 - 1.14| / 1.14 = 8.77 %."]
    else:
        L.append("Not available (see missing inputs).")
    L += ["", "## Run facts", ""]
    facts = [("particles", summary.get("particles")), ("steps", summary.get("steps")),
             ("simulated time (s)", summary.get("time")), ("dt (s)", summary.get("dt")),
             ("dt / critical", summary.get("dt_fraction_of_critical")),
             ("wall time (s)", summary.get("wall_seconds")),
             ("particle-steps/s", summary.get("particle_steps_per_second")),
             ("ranks", summary.get("ranks")), ("bonds intact", summary.get("bonds_intact")),
             ("bonds broken", summary.get("bonds_broken")),
             ("stopped early", summary.get("stopped_early"))]
    L += _table(["quantity", "value"], [[k, _fmt(v, 6)] for k, v in facts])
    if isinstance(summary.get("outflow"), dict) or isinstance(summary.get("feed"), dict):
        L += ["", f"Outflow: {_fmt(_get(summary, 'outflow', 'retired_particles'))} particles, "
              f"{_fmt(_get(summary, 'outflow', 'retired_mass'))} kg retired; feed rollers hold "
              f"{_fmt(_get(summary, 'feed', 'held_particles'))} particles, "
              f"{_fmt(_get(summary, 'feed', 'held_mass'))} kg."]

    L += ["", "## Rotor drive", ""]
    if drive is not None and drive.get("period"):
        rows = [["bodies", f"{drive['rotor']} + {len(drive['hammers'])} hammers"],
                ["smoothing window (s)", _fmt(drive["window_s"])],
                ["crushing period (s)", f"{_fmt(drive['period'][0])} .. {_fmt(drive['period'][1])}"
                 f" ({drive['period_source']})"],
                ["mean power (W)", _fmt(drive["mean_power"])],
                ["mean torque (N m)", _fmt(drive["mean_torque"])],
                ["drive energy over the crushing period (J)", _fmt(drive["drive_energy"])],
                ["total drive energy, whole run (J)", _fmt(drive["total_drive_energy"])],
                ["work on particles, rotor + hammers (J)", _fmt(drive["work_on_particles"])]]
        if masses:
            rows += [["stalk mass (kg)", f"{_fmt(masses['total'])} ({masses['total_source']})"],
                     ["held by the feed rollers (kg)",
                      f"{_fmt(masses['held'])} ({masses['held_source']})"],
                     ["fed into the chamber (kg)", _fmt(masses["fed"])],
                     ["discharged (kg)", f"{_fmt(masses['discharged'])} "
                      f"({masses['discharged_source'] or 'no data'})"]]
        if spec:
            rows += [["specific energy per kg fed (J/kg)", _fmt(spec["per_kg_fed"])],
                     ["specific energy per kg discharged (J/kg)", _fmt(spec["per_kg_discharged"])],
                     ["total drive energy per kg fed (J/kg)", _fmt(spec["total_per_kg_fed"])]]
        L += _table(["quantity", "value"], rows)
        L += ["", "Drive energy = rotor and hammer work on the particles (the free hammers' "
              "swing on their pins, a reversible exchange of kinetic energy with the rotor, is "
              "left out); power = its rate, boxcar-averaged over the window; torque = "
              "power / |rotor omega|; mean torque = drive energy / rotor angle turned. The "
              "total over the whole run also excludes the hammers' spin-up energy."]
    else:
        L.append("Not available (see missing inputs).")

    L += ["", "## Throughput", ""]
    if thr is not None and thr["discharged"]:
        L += _table(["quantity", "value"], [
            ["discharged mass (kg)", f"{_fmt(thr['final_mass'])} ({thr['column']})"],
            ["discharge period (s)", f"{_fmt(thr['first_time'])} .. {_fmt(thr['end_time'])}"
             + (" (still discharging at the end)" if thr["still_discharging"] else "")],
            ["mean mass flow (kg/s)", _fmt(thr["mean_rate_kg_s"])],
            ["mean mass flow (t/h)", _fmt(thr["mean_rate_t_h"])],
            ["10-90 % mass flow (kg/s)", _fmt(thr["rate_10_90_kg_s"])],
            ["10-90 % mass flow (t/h)", _fmt(thr["rate_10_90_t_h"])]])
    elif thr is not None:
        L.append(f"Nothing discharged yet ({thr['column']} is 0 up to the end of the run).")
    else:
        L.append("Not available (see missing inputs).")

    L += ["", "## Fragment size distribution", ""]
    if frags is not None:
        n_multi = sum(1 for f in frags["fragments"] if f["particles"] > 1)
        L += [f"Snapshot step {frags['step']}, t = {_fmt(frags['time'])} s: {frags['particles']} "
              f"particles, {frags['bonds']} intact bonds, {len(frags['fragments'])} fragments "
              f"({n_multi} of more than one particle); discharged = centroid below z = "
              f"{_fmt(frags['outlet_z'])} m. Length = extent along the principal axis + one "
              f"particle diameter; passing = mass fraction of fragments no longer than L.", ""]
        header = ["material", "fragments", "mass (kg)"] + \
            [f"<= {_fmt(v)} mm (%)" for v in sizes["lengths_mm"]] + \
            ["d10 (mm)", "d50 (mm)", "d90 (mm)"]
        rows = []
        for part in ("all", "discharged"):
            d = sizes[part]
            rows.append([part, d["fragments"], _fmt(d["mass"])] +
                        [_fmt(p * 100 if p is not None else None, 4) for p in d["passing"]] +
                        [_fmt(d["d10_mm"]), _fmt(d["d50_mm"]), _fmt(d["d90_mm"])])
        L += _table(header, rows)
        top = frags["fragments"][:10]
        L += ["", "Largest fragments:", ""]
        L += _table(["#", "particles", "mass (g)", "length (mm)", "centroid z (m)", "discharged",
                     "materials (mass %)"],
                    [[f["index"], f["particles"], _fmt(f["mass"] * 1e3), _fmt(f["length"] * 1e3),
                      _fmt(f["centroid"][2], 3), _fmt(f["discharged"]),
                      ", ".join(f"{k} {v * 100:.0f}" for k, v in f["materials"].items())]
                     for f in top])
    else:
        L.append("Not available (see missing inputs).")

    all_plots = plots + frame_paths
    if all_plots:
        L += ["", "## Plots", ""]
        L += [f"![{os.path.basename(p)}]({os.path.basename(p)})" for p in all_plots]
    if errors:
        L += ["", "## Missing inputs", ""] + [f"- {e}" for e in errors]

    def scalars(d):
        return {k: v for k, v in d.items() if not isinstance(v, np.ndarray)} if d else None

    result = {
        "run": {k: summary.get(k) for k in ("deck", "particles", "steps", "time", "dt",
                                            "wall_seconds", "particle_steps_per_second", "ranks",
                                            "bonds_intact", "bonds_broken", "stopped_early")},
        "discharged": bool(ftd and ftd["outlet_time"] is not None),
        "notes": notes,
        "missing_inputs": errors,
        "feed_to_discharge": ftd,
        "planes_z": {inlet: inlet_z, outlet: outlet_z, "outflow": outflow_z, "feed": feed_z},
        "drive": scalars(drive),
        "masses": masses,
        "specific_energy": spec,
        "throughput": scalars(thr),
        "fragments": None if frags is None else {
            "step": frags["step"], "time": frags["time"], "outlet_z": frags["outlet_z"],
            "particles": frags["particles"], "bonds": frags["bonds"],
            "total_mass": frags["total_mass"], "mass_source": frags["mass_source"],
            "count": len(frags["fragments"]),
            "multi_particle": sum(1 for f in frags["fragments"] if f["particles"] > 1),
            "largest": frags["fragments"][:20]},
        "size_distribution": sizes,
        "plots": [os.path.basename(p) for p in all_plots],
    }
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write("\n".join(L) + "\n")
    with open(os.path.join(out_dir, "crusher_summary.json"), "w") as f:
        json.dump(_jsonable(result), f, indent=2)
        f.write("\n")
    result["report"] = os.path.join(out_dir, "report.md")
    result["summary_json"] = os.path.join(out_dir, "crusher_summary.json")
    return result


def _floats(text, what):
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: expected comma-separated numbers, got {text!r}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run_dir", help="output folder of 'stalkdem run'")
    p.add_argument("--out", required=True, help="report folder (created)")
    p.add_argument("--frames", type=lambda s: _floats(s, "--frames"), default=None,
                   help="snapshot times (s) for the side-view frames, comma-separated")
    p.add_argument("--n-frames", type=int, default=4, help="evenly spaced frames by default")
    p.add_argument("--lengths-mm", type=lambda s: _floats(s, "--lengths-mm"),
                   default=list(DEFAULT_LENGTHS_MM), help="sieve lengths (mm)")
    p.add_argument("--window-s", type=float, default=DEFAULT_POWER_WINDOW_S,
                   help="power smoothing window (s); default one revolution at 1600 rpm")
    p.add_argument("--inlet", default="inlet", help="inlet monitor plane name")
    p.add_argument("--outlet", default="outlet", help="outlet monitor plane name")
    args = p.parse_args(argv)
    if not os.path.isdir(args.run_dir):
        print(f"error: {args.run_dir}: not a folder (expected a 'stalkdem run' output folder)",
              file=sys.stderr)
        return 2
    try:
        result = write_report(args.run_dir, args.out, frames=args.frames,
                              lengths_mm=args.lengths_mm, inlet=args.inlet, outlet=args.outlet,
                              window_s=args.window_s, n_frames=args.n_frames)
    except (MissingInput, ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {result['report']} and {result['summary_json']} "
          f"({len(result['plots'])} plots){'' if result['discharged'] else '; not discharged yet'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
