#!/usr/bin/python3
"""Read stalkdem snapshot files (snapshots.h5, written by stalkdem::SnapshotWriter).

Each snapshot is a group /step_<10-digit step> with attributes ``time`` (s) and ``step``
and one dataset per quantity; see src/io/snapshot_writer.hpp for the layout. Only h5py and
numpy are needed, no XDMF:

    >>> from stalkdem_h5 import read_snapshots
    >>> for snap in read_snapshots("out/snapshots.h5"):
    ...     print(snap["step"], snap["time"], len(snap["id"]), len(snap["bond_ids"]))

The moving rigid bodies (bodies.h5, stalkdem::BodyWriter) are read with read_bodies(path).

Run as a script for a summary:  /usr/bin/python3 postproc/stalkdem_h5.py out/
"""

import os
import sys

import h5py
import numpy as np

#: Datasets of every snapshot, with their row width (1 = one value per row).
PARTICLE_FIELDS = {
    "id": 1,
    "material": 1,
    "radius": 1,
    "position": 3,
    "velocity": 3,
    "angular_velocity": 3,
    "force": 3,
}
BOND_FIELDS = {
    "bond_ids": 2,
    "bond_connectivity": 2,
    "bond_normal_force": 3,
    "bond_shear_force": 3,
    "bond_sigma_max": 1,
    "bond_tau_max": 1,
}

H5_NAME = "snapshots.h5"


def _h5_path(path):
    """Accept the .h5 file, its folder, or the .xdmf index next to it."""
    path = os.fspath(path)
    if os.path.isdir(path):
        return os.path.join(path, H5_NAME)
    if path.endswith(".xdmf"):
        return os.path.join(os.path.dirname(path), H5_NAME)
    return path


def _units(dataset):
    """The dataset's 'units' attribute as str ('' when it has none)."""
    value = dataset.attrs.get("units", b"")
    if isinstance(value, (bytes, np.bytes_)):
        value = value.decode("ascii", "replace")
    return str(value).rstrip("\0")


def _read_group(group):
    """One snapshot as a dict of numpy arrays plus step, time, units and name."""
    snap = {
        "name": group.name.lstrip("/"),
        "step": int(group.attrs["step"]),
        "time": float(group.attrs["time"]),
        "units": {},
    }
    for field in list(PARTICLE_FIELDS) + list(BOND_FIELDS):
        if field not in group:
            raise KeyError(f"{group.file.filename}: {group.name} has no dataset '{field}'")
        dataset = group[field]
        snap[field] = dataset[()]
        unit = _units(dataset)
        if unit:
            snap["units"][field] = unit
    return snap


def read_snapshots(path):
    """All snapshots of a run, sorted by step: a list of dicts.

    Each dict has 'step' (int), 'time' (float, s), 'name' (group name), 'units'
    ({dataset: unit}) and one numpy array per dataset: id (N,), material (N,), radius (N,),
    position/velocity/angular_velocity/force (N, 3), bond_ids (M, 2), bond_connectivity
    (M, 2, rows into the particle arrays of the same snapshot), bond_normal_force and
    bond_shear_force (M, 3), bond_sigma_max and bond_tau_max (M,).
    """
    h5 = _h5_path(path)
    with h5py.File(h5, "r") as f:
        groups = [f[name] for name in f if name.startswith("step_")]
        snaps = [_read_group(g) for g in groups]
    return sorted(snaps, key=lambda s: s["step"])


BODIES_H5_NAME = "bodies.h5"


def _bodies_h5_path(path):
    """Accept bodies.h5, its folder, or the bodies.xdmf index next to it."""
    path = os.fspath(path)
    if os.path.isdir(path):
        return os.path.join(path, BODIES_H5_NAME)
    if path.endswith(".xdmf"):
        return os.path.join(os.path.dirname(path), BODIES_H5_NAME)
    return path


def read_bodies(path):
    """All rigid-body steps of a run (bodies.h5, written by stalkdem::BodyWriter), by step.

    Returns a list of dicts with 'step' (int), 'time' (float, s), 'name' (group name) and
    'bodies': {group name: body}, where each body dict has 'name' (the body's own name),
    'vertices' (V, 3, world coordinates at that step, m), 'faces' (F, 3, int64 rows into
    vertices; the same array for every step), 'angle' (rad), 'angular_velocity' (rad/s),
    'force' (3, N), 'torque' (3, N m), 'torque_axis' (N m), 'displacement' (3, m),
    'rotation' (3, 3) and 'translation' (3, m) with vertices = reference @ rotation.T +
    translation. See src/io/body_writer.hpp for the layout.
    """
    h5 = _bodies_h5_path(path)
    with h5py.File(h5, "r") as f:
        if "mesh" not in f:
            raise KeyError(f"{h5}: no /mesh group (not a bodies.h5 file?)")
        meshes = {}
        for key, group in f["mesh"].items():
            name = group.attrs.get("name", key.encode("ascii"))
            if isinstance(name, (bytes, np.bytes_)):
                name = name.decode("utf-8", "replace")
            meshes[key] = {"name": str(name).rstrip("\0"), "faces": group["faces"][()]}
        steps = []
        for step_name in f:
            if not step_name.startswith("step_"):
                continue
            group = f[step_name]
            bodies = {}
            for key, body in group.items():
                if key not in meshes:
                    raise KeyError(f"{h5}: {group.name}/{key} has no /mesh/{key}")
                entry = {"name": meshes[key]["name"], "faces": meshes[key]["faces"]}
                entry["vertices"] = body["vertices"][()]
                for attr, value in body.attrs.items():
                    value = np.asarray(value)
                    entry[attr] = float(value) if value.ndim == 0 else value
                bodies[key] = entry
            steps.append(
                {
                    "name": step_name,
                    "step": int(group.attrs["step"]),
                    "time": float(group.attrs["time"]),
                    "bodies": bodies,
                }
            )
    return sorted(steps, key=lambda s: s["step"])


def summary(snaps):
    """Lines describing each snapshot: step, time, particle and bond counts."""
    lines = [f"{len(snaps)} snapshot(s)"]
    lines.append(f"{'step':>12} {'time [s]':>14} {'particles':>10} {'bonds':>8}")
    for s in snaps:
        lines.append(
            f"{s['step']:>12d} {s['time']:>14.6g} {len(s['id']):>10d} {len(s['bond_ids']):>8d}"
        )
    return lines


def main(argv):
    if len(argv) != 2:
        print(f"usage: {argv[0]} <snapshots.h5 | output folder | snapshots.xdmf>", file=sys.stderr)
        return 2
    try:
        snaps = read_snapshots(argv[1])
    except (OSError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print("\n".join(summary(snaps)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
