#!/usr/bin/python3
"""Observables of stalkdem runs that the paper compares with its tests.

The paper (Zhang et al. 2020, corn-stalk DEM) reports three numbers per specimen: the energy
an impact hammer loses when it breaks the stalk, and the peak force of a three-point bending
test and of a compression test. This module turns stalkdem's outputs (timeseries.csv,
broken_bonds.csv, snapshots.h5; see postproc/FORMAT.md) into those numbers and a few more that
help to judge a run (stiffness, post-peak drop, energy to peak, where the stalk broke).

It knows nothing about the test decks: the caller picks the columns (which body's force, which
energy terms) and passes plain arrays.

Only numpy, h5py and the standard library are used (Debian 12 packages).
"""

import csv
import os

import numpy as np

TIMESERIES_NAME = "timeseries.csv"
BROKEN_BONDS_NAME = "broken_bonds.csv"
SNAPSHOTS_NAME = "snapshots.h5"


def _resolve(path, default_name):
    """Accept a run's output folder as well as the file itself."""
    path = os.fspath(path)
    if os.path.isdir(path):
        return os.path.join(path, default_name)
    return path


def _read_csv_columns(path):
    """Header names and the rows (lists of strings) of a comma-separated file.

    Raises ValueError for an empty file or a row whose length differs from the header's, so
    that a truncated or corrupted output is reported rather than silently misread.
    """
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{path}: empty file (no header row)") from None
        header = [h.strip() for h in header]
        rows = []
        for line_no, row in enumerate(reader, start=2):
            if not row:
                continue  # a blank line (e.g. the end of a header-only file)
            if len(row) != len(header):
                raise ValueError(
                    f"{path}:{line_no}: {len(row)} fields, the header has {len(header)}"
                )
            rows.append(row)
    return header, rows


def read_timeseries(path):
    """Columns of stalkdem's timeseries.csv as float numpy arrays keyed by header name.

    ``path`` is the CSV file or the run's output folder. The first column must be ``time``
    (the driver writes it first); every value is parsed as a float (counts such as
    ``contacts`` included), so the arrays can be used directly in arithmetic. A header-only
    file gives empty arrays.
    """
    path = _resolve(path, TIMESERIES_NAME)
    header, rows = _read_csv_columns(path)
    if not header or header[0] != "time":
        raise ValueError(f"{path}: the first column is '{header[0] if header else ''}', not 'time'")
    if len(set(header)) != len(header):
        raise ValueError(f"{path}: repeated column names in the header")
    try:
        table = np.array(rows, dtype=float).reshape(len(rows), len(header))
    except ValueError as err:
        raise ValueError(f"{path}: a value is not a number ({err})") from None
    return {name: table[:, i].copy() for i, name in enumerate(header)}


def _as_curve(displacement, force):
    """Validated 1-D float arrays of a force-displacement curve."""
    d = np.asarray(displacement, dtype=float).ravel()
    f = np.asarray(force, dtype=float).ravel()
    if d.size != f.size:
        raise ValueError(f"displacement has {d.size} points but force has {f.size}")
    if d.size < 2:
        raise ValueError(f"a curve needs at least 2 points, got {d.size}")
    for name, a in (("displacement", d), ("force", f)):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ValueError(f"{name} is not finite (NaN or inf) at index {int(bad[0])}")
    return d, f


def _crossing(d, f, level, stop):
    """Displacement where the curve first reaches ``level`` at or before index ``stop``.

    Linear interpolation between the two samples around the crossing; used as a fallback for
    the stiffness when the window holds fewer than two samples (a coarse curve).
    """
    idx = np.flatnonzero(f[: stop + 1] >= level)
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return d[0]
    f0, f1 = f[i - 1], f[i]
    if f1 == f0:
        return d[i]
    return d[i - 1] + (level - f0) * (d[i] - d[i - 1]) / (f1 - f0)


def curve_features(displacement, force, *, stiffness_window=(0.1, 0.4), drop_window=None):
    """Scalar features of a force-displacement curve (bending or compression test).

    Displacement (m) and force (N) are both positive in the loading direction.

    Returns a dict with
      - ``peak_force`` (N): the maximum of the raw force samples. No smoothing is applied, so
        on a noisy DEM curve this includes the noise at the peak; the paper's "fracture
        force" is likewise the maximum of its recorded curve. Smooth the force first if
        that is not wanted.
      - ``displacement_at_peak`` (m) and ``peak_index`` (first sample of the maximum).
      - ``initial_stiffness`` (N/m): least-squares slope of force against displacement over
        the rising branch, i.e. the samples from the start up to the first one that reaches
        ``stiffness_window[1] * peak``, keeping those with force between
        ``stiffness_window[0] * peak`` and ``stiffness_window[1] * peak``. Starting the
        window above zero skips the seating of the fixture (force near zero while contact
        is being made). With fewer than two such samples the secant between the
        interpolated crossings of the two levels is used (``stiffness_points`` = 0); NaN if
        even that is impossible.
      - ``post_peak_drop``: fraction of the peak lost afterwards, (peak - min force after the
        peak) / peak, where "after" means samples past the peak whose displacement is at most
        ``drop_window`` metres beyond the peak's (default: to the end). 0 when the curve has
        no post-peak part.
      - ``force_min_after_peak`` (N): that minimum.
      - ``energy_to_peak`` (J): trapezoid integral of force d(displacement) up to the peak.
      - ``n_points``: number of samples.

    Raises ValueError for empty, mismatched or non-finite input, for a force that never
    becomes positive, or for an invalid stiffness window.
    """
    d, f = _as_curve(displacement, force)
    lo, hi = (float(v) for v in stiffness_window)
    if not 0.0 <= lo < hi <= 1.0:
        raise ValueError(
            f"stiffness_window must satisfy 0 <= low < high <= 1, got {stiffness_window}"
        )
    ipk = int(np.argmax(f))
    peak = float(f[ipk])
    if peak <= 0.0:
        raise ValueError("the force is never positive (no loading in the given direction?)")

    # Rising branch: up to the first sample that reaches the top of the window.
    i_hi = int(np.flatnonzero(f[: ipk + 1] >= hi * peak)[0])
    branch = np.arange(i_hi + 1)
    sel = branch[(f[branch] >= lo * peak) & (f[branch] <= hi * peak)]
    stiffness = float("nan")
    n_stiff = 0
    if sel.size >= 2 and np.ptp(d[sel]) > 0.0:
        slope, _ = np.polyfit(d[sel], f[sel], 1)
        stiffness = float(slope)
        n_stiff = int(sel.size)
    else:
        d_lo = _crossing(d, f, lo * peak, ipk)
        d_hi = _crossing(d, f, hi * peak, ipk)
        if d_lo is not None and d_hi is not None and d_hi != d_lo:
            stiffness = float((hi - lo) * peak / (d_hi - d_lo))

    after = np.arange(ipk, d.size)
    if drop_window is not None:
        if drop_window < 0:
            raise ValueError(f"drop_window must be >= 0, got {drop_window}")
        after = after[d[after] <= d[ipk] + drop_window]
    f_min = float(np.min(f[after]))  # includes the peak itself: drop 0 without a post-peak part

    energy = float(np.trapz(f[: ipk + 1], d[: ipk + 1])) if ipk > 0 else 0.0
    return {
        "peak_force": peak,
        "displacement_at_peak": float(d[ipk]),
        "peak_index": ipk,
        "initial_stiffness": stiffness,
        "stiffness_points": n_stiff,
        "post_peak_drop": (peak - f_min) / peak,
        "force_min_after_peak": f_min,
        "energy_to_peak": energy,
        "n_points": int(d.size),
    }


def first_contact_time(time, contact_count_or_force, threshold=0.0):
    """First time at which ``abs(signal) > threshold`` (e.g. a body's contact count or force).

    Returns None when the signal never exceeds the threshold (the hammer missed), so that
    the caller decides whether that is an error.
    """
    t = np.asarray(time, dtype=float).ravel()
    s = np.asarray(contact_count_or_force, dtype=float).ravel()
    if t.size != s.size:
        raise ValueError(f"time has {t.size} samples but the signal has {s.size}")
    idx = np.flatnonzero(np.abs(np.nan_to_num(s)) > threshold)
    return float(t[idx[0]]) if idx.size else None


def last_contact_time(time, contact_count_or_force, threshold=0.0):
    """Last time at which ``abs(signal) > threshold``; None when it never does."""
    t = np.asarray(time, dtype=float).ravel()
    s = np.asarray(contact_count_or_force, dtype=float).ravel()
    if t.size != s.size:
        raise ValueError(f"time has {t.size} samples but the signal has {s.size}")
    idx = np.flatnonzero(np.abs(np.nan_to_num(s)) > threshold)
    return float(t[idx[-1]]) if idx.size else None


def impact_energy(time, energy, contact_time_first, contact_time_last=None, *, window=None):
    """Energy the impact hammer loses in breaking the stalk (the paper's impact observable).

    ``energy`` is the hammer's mechanical energy (kinetic + potential; the caller sums the
    timeseries columns). The energy before is its mean over ``[t_first - window, t_first)``,
    just before the first contact; the energy after is its mean over the last ``window``
    seconds of the record or, when ``contact_time_last`` is given, over
    ``(t_last, t_last + window]``. Averages are used so that the sampling noise of a swinging
    hammer does not enter the difference.

    ``window`` (s) defaults to 10 % of the record's time span. When a window holds no
    sample, the nearest sample on the correct side is used (the last one before the contact,
    the first one after ``t_last``).

    Returns dict(energy_before, energy_after, consumed, n_before, n_after); consumed =
    energy_before - energy_after (J).
    """
    t = np.asarray(time, dtype=float).ravel()
    e = np.asarray(energy, dtype=float).ravel()
    if t.size == 0:
        raise ValueError("empty time series")
    if t.size != e.size:
        raise ValueError(f"time has {t.size} samples but energy has {e.size}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(e))):
        raise ValueError("time or energy is not finite (NaN or inf)")
    if contact_time_first is None:
        raise ValueError("no first contact time (the hammer never touched the stalk?)")
    t1 = float(contact_time_first)
    if window is None:
        window = 0.1 * (t[-1] - t[0])
    if window < 0:
        raise ValueError(f"window must be >= 0, got {window}")

    before = np.flatnonzero((t < t1) & (t >= t1 - window))
    if before.size == 0:
        before = np.flatnonzero(t < t1)[-1:]
    if before.size == 0:
        raise ValueError(f"no sample before the first contact at t = {t1:g} s")

    if contact_time_last is None:
        after = np.flatnonzero(t >= t[-1] - window)
    else:
        t2 = float(contact_time_last)
        if t2 < t1:
            raise ValueError(f"contact_time_last {t2:g} s is before contact_time_first {t1:g} s")
        after = np.flatnonzero((t > t2) & (t <= t2 + window))
        if after.size == 0:
            after = np.flatnonzero(t > t2)[:1]
        if after.size == 0:
            raise ValueError(f"no sample after the last contact at t = {t2:g} s")

    e_before = float(np.mean(e[before]))
    e_after = float(np.mean(e[after]))
    return {
        "energy_before": e_before,
        "energy_after": e_after,
        "consumed": e_before - e_after,
        "n_before": int(before.size),
        "n_after": int(after.size),
    }


def _pair_name(material_of_gid, id_a, id_b):
    """Sorted "a-b" material names of a bond; "unknown" when either id is not mapped."""
    a = material_of_gid.get(id_a) if material_of_gid else None
    b = material_of_gid.get(id_b) if material_of_gid else None
    if a is None or b is None:
        return "unknown"
    return "-".join(sorted((str(a), str(b))))


def _gid(text, path):
    """A particle id from the CSV (written as an integer; tolerate '12.0')."""
    try:
        return int(text)
    except ValueError:
        value = float(text)
        if not value.is_integer():
            raise ValueError(f"{path}: particle id '{text}' is not an integer") from None
        return int(value)


def break_summary(broken_bonds_csv, material_of_gid, axis=2, edges=None, until=None):
    """Counts and location of the broken bonds of a run (broken_bonds.csv).

    ``broken_bonds_csv`` is the file or the run's output folder (header
    ``time,x,y,z,id_a,id_b,mode,sigma_max,tau_max``). ``material_of_gid`` maps particle ids
    to material names (see materials_from_snapshot); None or missing ids count as
    "unknown". ``axis`` (0, 1, 2 or 'x', 'y', 'z') is the coordinate along which the fracture
    location is summarised (the stalk's axis), ``edges`` optional histogram bin edges (m).

    Returns a dict with ``total``, ``by_mode`` ({mode string as written: count}), ``by_pair``
    ({"a-b": count}, names sorted), ``first_time`` / ``last_time`` (s, None without breaks),
    ``location`` = {axis, median, q10, q90} of the break coordinate (NaN without breaks; the
    10/90 % quantiles show how spread the damage is), with ``edges``, ``histogram`` =
    {edges, counts}, and with a time ``until`` (s), ``by_pair_until``: by_pair of the bonds
    broken at or before it (which bonds a first fracture broke).
    """
    path = _resolve(broken_bonds_csv, BROKEN_BONDS_NAME)
    header, rows = _read_csv_columns(path)
    need = ["time", "x", "y", "z", "id_a", "id_b", "mode"]
    missing = [c for c in need if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
    if isinstance(axis, str):
        if axis not in ("x", "y", "z"):
            raise ValueError(f"axis must be 0, 1, 2, 'x', 'y' or 'z', got '{axis}'")
        axis = "xyz".index(axis)
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1, 2, 'x', 'y' or 'z', got {axis}")
    col = {name: i for i, name in enumerate(header)}

    by_mode = {}
    by_pair = {}
    by_pair_until = {}
    coords = np.empty(len(rows))
    times = np.empty(len(rows))
    for k, row in enumerate(rows):
        mode = row[col["mode"]].strip()
        by_mode[mode] = by_mode.get(mode, 0) + 1
        id_a = _gid(row[col["id_a"]], path)
        id_b = _gid(row[col["id_b"]], path)
        pair = _pair_name(material_of_gid, id_a, id_b)
        by_pair[pair] = by_pair.get(pair, 0) + 1
        coords[k] = float(row[col["xyz"[axis]]])
        times[k] = float(row[col["time"]])
        if until is not None and times[k] <= until:
            by_pair_until[pair] = by_pair_until.get(pair, 0) + 1

    if coords.size:
        q10, median, q90 = (float(v) for v in np.quantile(coords, [0.1, 0.5, 0.9]))
    else:
        q10 = median = q90 = float("nan")
    out = {
        "total": len(rows),
        "by_mode": dict(sorted(by_mode.items())),
        "by_pair": dict(sorted(by_pair.items())),
        "first_time": float(times.min()) if times.size else None,
        "last_time": float(times.max()) if times.size else None,
        "location": {"axis": "xyz"[axis], "median": median, "q10": q10, "q90": q90},
    }
    if until is not None:
        out["by_pair_until"] = dict(sorted(by_pair_until.items()))
    if edges is not None:
        edges = np.asarray(edges, dtype=float)
        counts, _ = np.histogram(coords, bins=edges)
        out["histogram"] = {"edges": edges.tolist(), "counts": counts.astype(int).tolist()}
    return out


def _text(value):
    """An HDF5 string attribute or dataset element as str."""
    if isinstance(value, (bytes, np.bytes_)):
        value = value.decode("utf-8", "replace")
    return str(value).rstrip("\0")


def materials_from_snapshot(snapshots_h5, material_names=None, step=None):
    """{particle gid: material name} from a run's snapshots.h5 (first snapshot by default).

    snapshots.h5 stores each particle's ``id`` and integer ``material`` index (the order of
    the deck's [[materials]] tables; see postproc/FORMAT.md) but not the names. The names
    come from ``material_names`` (a list in deck order, or a dict {index: name}); else from a
    ``material_names`` attribute of the file or the snapshot group, should a later writer add
    one; else they are "material_<index>".

    Only the ``id`` and ``material`` datasets of one snapshot are read (h5py), so this is
    cheap even for long runs. ``step`` picks the snapshot by step number.
    """
    import h5py  # only this function needs it

    path = _resolve(snapshots_h5, SNAPSHOTS_NAME)
    if os.fspath(path).endswith(".xdmf"):
        path = os.path.join(os.path.dirname(path), SNAPSHOTS_NAME)
    with h5py.File(path, "r") as f:
        groups = sorted(
            (g for g in f if g.startswith("step_")), key=lambda g: int(f[g].attrs["step"])
        )
        if not groups:
            raise ValueError(f"{path}: no snapshot groups (step_*)")
        if step is None:
            name = groups[0]
        else:
            matches = [g for g in groups if int(f[g].attrs["step"]) == int(step)]
            if not matches:
                raise ValueError(f"{path}: no snapshot of step {step}")
            name = matches[0]
        group = f[name]
        for needed in ("id", "material"):
            if needed not in group:
                raise ValueError(f"{path}: /{name} has no dataset '{needed}'")
        ids = group["id"][()]
        mats = group["material"][()]
        stored = None
        for holder in (group, f):
            if "material_names" in holder.attrs:
                stored = [_text(v) for v in np.atleast_1d(holder.attrs["material_names"])]
                break

    names = material_names if material_names is not None else stored
    if names is None:
        lookup = {}
    elif isinstance(names, dict):
        lookup = {int(k): str(v) for k, v in names.items()}
    else:
        lookup = {i: str(v) for i, v in enumerate(names)}
    out = {}
    for gid, m in zip(ids.tolist(), mats.tolist()):
        m = int(m)
        if names is not None and m not in lookup:
            raise ValueError(f"{path}: material index {m} has no name (got {len(lookup)} names)")
        out[int(gid)] = lookup.get(m, f"material_{m}")
    return out


# The first fracture: the load falls 10 % below its running maximum, once that exceeds 10 N
# (runs/paper/cases.py arms the first-fracture [stop] with the same two values).
FIRST_FRACTURE_DROP = 0.1
FIRST_FRACTURE_ARM = 10.0  # N


def first_fracture_samples(force, drop=FIRST_FRACTURE_DROP, arm=FIRST_FRACTURE_ARM,
                           bonds_broken=None):
    """(peak, dropped) samples of the first fracture: `dropped` is the first sample where the
    load has fallen `drop` below its running maximum (after the load exceeded `arm` N), `peak`
    where that maximum stood; (the overall maximum's sample, None) when the load never falls
    that far; (None, None) for an empty record. With `bonds_broken` (the broken-bond count per
    sample) a drop counts only when bonds broke since the running maximum: a contact settling
    or ringing drop is not a fracture."""
    best, at = None, None
    for i, f in enumerate(force):
        if best is None or f > best:
            best, at = f, i
        if best > arm and f < (1 - drop) * best and (
                bonds_broken is None or bonds_broken[i] > bonds_broken[at]):
            return at, i
    return at, None


def first_fracture_peak(force, drop=FIRST_FRACTURE_DROP, arm=FIRST_FRACTURE_ARM,
                        bonds_broken=None):
    """The load at the first fracture (first_fracture_samples' peak); 0 for an empty record
    or one that never pushes. Unlike the overall maximum it does not depend on which of the
    post-fracture collapse paths a run takes (runs/paper/rate_study_brittle/rate_study.md)."""
    at = first_fracture_samples(force, drop, arm, bonds_broken)[0]
    return 0.0 if at is None else max(0.0, force[at])
