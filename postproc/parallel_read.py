#!/usr/bin/python3
"""Read one stalkdem snapshot on several MPI ranks, each rank a contiguous slice of it.

Particle rows of a snapshot are sorted by gid and bond rows by (gid_a, gid_b) over all ranks
of the run that wrote it (see postproc/FORMAT.md), so a reader on K ranks can split the file
by rows, whatever the rank count of the writer: rank r takes the particle rows
[r N / K, (r + 1) N / K) and the bonds whose gid_a lies between the first gid of its slice
and the first gid of the next rank's slice (every bond row on exactly one rank).

The file is opened with h5py's MPI-IO driver when h5py was built with MPI
(``h5py.get_config().mpi``; Debian's python3-h5py-mpi, picked by ``import h5py`` under
mpiexec), otherwise every rank opens it read-only on its own. Without mpi4py it runs as one
rank.

    >>> from parallel_read import read_slice
    >>> from mpi4py import MPI
    >>> part = read_slice("out/", MPI.COMM_WORLD)     # the last snapshot
    >>> part["id"], part["position"], part["bond_ids"]  # this rank's rows

Command line (rank 0 prints one JSON line; exit status 1 on any failed check):

    mpiexec -n K /usr/bin/python3 postproc/parallel_read.py SNAPSHOT_DIR --check [--step N]
        [--no-mpio]
"""

import argparse
import bisect
import json
import math
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from stalkdem_h5 import BOND_FIELDS, PARTICLE_FIELDS, _h5_path  # noqa: E402

#: Particle datasets read per slice: those of stalkdem_h5 plus the XDMF vertex index.
SLICE_PARTICLE_FIELDS = dict(PARTICLE_FIELDS, vertex_index=1)


class SerialComm:
    """The few mpi4py communicator calls used here, for one process without mpi4py."""

    rank = 0
    size = 1

    def allgather(self, value):
        return [value]

    def allreduce(self, value, op=None):
        return value


def world():
    """MPI.COMM_WORLD, or a SerialComm when mpi4py is not installed."""
    try:
        from mpi4py import MPI
    except ImportError:
        return SerialComm()
    return MPI.COMM_WORLD


def rank_slice(n, size, rank):
    """Rows [start, stop) of rank ``rank`` out of ``size`` for ``n`` rows: balanced, contiguous
    and in rank order, so the slices of all ranks cover 0..n-1 exactly once."""
    return n * rank // size, n * (rank + 1) // size


def open_file(path, comm, mpio=True):
    """(h5py.File, driver name): MPI-IO when h5py has MPI, comm is an MPI communicator and
    ``mpio`` is true, else an ordinary read-only open on each rank (independent reads of one
    shared file, which any h5py can do)."""
    h5 = _h5_path(path)
    if mpio and h5py.get_config().mpi and not isinstance(comm, SerialComm):
        return h5py.File(h5, "r", driver="mpio", comm=comm), "mpio"
    return h5py.File(h5, "r"), "independent"


def step_groups(f):
    """Names of the snapshot groups of an open file, by step."""
    names = [name for name in f if name.startswith("step_") and name[5:].isdigit()]
    return sorted(names, key=lambda name: int(name[5:]))


class _FirstColumn:
    """bond_ids[:, 0] as a lazy sequence, for bisect: log2(M) one-element reads."""

    def __init__(self, dataset):
        self._dataset = dataset

    def __len__(self):
        return self._dataset.shape[0]

    def __getitem__(self, row):
        return int(self._dataset[row, 0])


def _bond_row(group, n, size, rank):
    """First bond row of rank ``rank``: bonds are sorted by gid_a, and rank r takes those with
    gid_a from the first gid of its particle slice up to (not including) the next rank's, rank 0
    everything below and the last rank everything above, so each bond row lands on one rank."""
    m = group["bond_ids"].shape[0]
    if rank == 0:
        return 0
    start, _ = rank_slice(n, size, rank)
    if rank == size or start >= n:
        return m
    return bisect.bisect_left(_FirstColumn(group["bond_ids"]), int(group["id"][start]))


def read_slice(path, comm=None, step=None, mpio=True):
    """This rank's part of one snapshot (the last one unless ``step`` is given): a dict with
    'step', 'time', 'name', 'driver', 'n_particles' (N), 'n_bonds' (M), 'start' and 'stop' (its
    particle rows), 'bond_start' and 'bond_stop' (its bond rows), one numpy array per dataset
    holding those rows, and 'partner_rows' and 'partner_ids' (the id column over the rows that
    its bond_connectivity names: ids from row partner_rows[0] up to partner_rows[1], for
    check_slice). ``mpio=False`` skips the MPI-IO driver (see open_file). Collective:
    every rank of ``comm`` must call it."""
    comm = comm if comm is not None else world()
    f, driver = open_file(path, comm, mpio)
    with f:
        names = step_groups(f)
        if not names:
            raise KeyError(f"{f.filename}: no snapshot groups")
        name = names[-1] if step is None else f"step_{int(step):010d}"
        if name not in f:
            raise KeyError(f"{f.filename}: no snapshot {name}")
        group = f[name]
        n = group["id"].shape[0]
        start, stop = rank_slice(n, comm.size, comm.rank)
        bond_start = _bond_row(group, n, comm.size, comm.rank)
        bond_stop = max(bond_start, _bond_row(group, n, comm.size, comm.rank + 1))
        part = {
            "name": name,
            "step": int(group.attrs["step"]),
            "time": float(group.attrs["time"]),
            "driver": driver,
            "n_particles": n,
            "n_bonds": group["bond_ids"].shape[0],
            "start": start,
            "stop": stop,
            "bond_start": bond_start,
            "bond_stop": bond_stop,
        }
        for field in SLICE_PARTICLE_FIELDS:
            part[field] = group[field][start:stop]
        for field in BOND_FIELDS:
            part[field] = group[field][bond_start:bond_stop]
        # One contiguous read of the ids that the connectivity names (partners may be anywhere).
        rows = part["bond_connectivity"].ravel()
        rows = rows[(rows >= 0) & (rows < n)]
        lo, hi = (int(rows.min()), int(rows.max()) + 1) if len(rows) else (0, 0)
        part["partner_rows"] = (lo, hi)
        part["partner_ids"] = group["id"][lo:hi]
    return part


def _local_problems(part):
    """Problems within this rank's slice (list of str)."""
    errors = []
    n = part["n_particles"]
    local_rows = part["stop"] - part["start"]
    local_bonds = part["bond_stop"] - part["bond_start"]
    for fields, rows in ((SLICE_PARTICLE_FIELDS, local_rows), (BOND_FIELDS, local_bonds)):
        for field, width in fields.items():
            shape = part[field].shape
            if shape != ((rows,) if width == 1 else (rows, width)):
                errors.append(f"{field}: shape {shape}, expected ({rows}, {width})")
    if errors:
        return errors  # the checks below assume the shapes
    ids = part["id"].astype(np.uint64)
    if len(ids) > 1 and not np.all(ids[1:] > ids[:-1]):
        errors.append(f"ids not strictly increasing in rows {part['start']}..{part['stop']}")
    if not np.array_equal(part["vertex_index"], np.arange(part["start"], part["stop"])):
        errors.append("vertex_index is not the row number")
    bids = part["bond_ids"].astype(np.uint64)
    conn = part["bond_connectivity"]
    if local_bonds == 0:
        return errors
    if not np.all(bids[:, 0] < bids[:, 1]):
        errors.append("a bond has gid_a >= gid_b")
    a, b = bids[:, 0], bids[:, 1]
    if not np.all((a[1:] > a[:-1]) | ((a[1:] == a[:-1]) & (b[1:] > b[:-1]))):
        errors.append("bond rows not strictly increasing in (gid_a, gid_b)")
    if len(ids) == 0 or bids[0, 0] < ids[0] or bids[-1, 0] > ids[-1]:
        errors.append("a bond's gid_a lies outside this rank's particle slice")
    if np.any(conn < 0) or np.any(conn >= n):
        errors.append("bond_connectivity points outside the particle rows")
        return errors
    at = part["partner_ids"].astype(np.uint64)[conn - part["partner_rows"][0]]
    wrong = np.flatnonzero(np.any(at != bids, axis=1))
    if len(wrong):
        j = wrong[0]
        errors.append(
            f"{len(wrong)} bond(s) point at rows of other ids, e.g. ({bids[j, 0]}, {bids[j, 1]})"
            f" at rows of ({at[j, 0]}, {at[j, 1]})"
        )
    return errors


def _edge(part):
    """What the other ranks need to see of this slice: rows, first and last id and bond."""
    ids, bids = part["id"], part["bond_ids"]
    return (
        part["start"],
        part["stop"],
        int(ids[0]) if len(ids) else None,
        int(ids[-1]) if len(ids) else None,
        part["bond_start"],
        part["bond_stop"],
        tuple(int(g) for g in bids[0]) if len(bids) else None,
        tuple(int(g) for g in bids[-1]) if len(bids) else None,
    )


def _fit_problems(edges, n, m):
    """Problems with how the slices of all ranks fit together: in rank order, row slices must
    follow each other from 0 to N (M for bonds), and each non-empty one must start above the
    last id (bond) of the slices before it."""
    errors = []
    last_id, last_bond, last_row, last_bond_row = None, None, 0, 0
    for r, (start, stop, first, last, bstart, bstop, bfirst, blast) in enumerate(edges):
        if start != last_row:
            errors.append(f"rank {r} starts at particle row {start}, expected {last_row}")
        if bstart != last_bond_row:
            errors.append(f"rank {r} starts at bond row {bstart}, expected {last_bond_row}")
        last_row, last_bond_row = stop, bstop
        if first is not None:
            if last_id is not None and first <= last_id:
                errors.append(f"rank {r}'s first id {first} is not above {last_id}")
            last_id = last
        if bfirst is not None:
            if last_bond is not None and bfirst <= last_bond:
                errors.append(f"rank {r}'s first bond {bfirst} is not above {last_bond}")
            last_bond = blast
    if last_row != n:
        errors.append(f"particle slices end at row {last_row}, the file has {n}")
    if last_bond_row != m:
        errors.append(f"bond slices end at row {last_bond_row}, the file has {m}")
    return errors


def check_slice(part, comm):
    """Problems with this rank's slice and with how the slices fit together, so that together
    they hold every gid (and every bond) exactly once and in order, with consistent
    connectivity. A list of str, the same on every rank; empty when all is well. Collective."""
    everyone = comm.allgather(_local_problems(part))
    errors = [f"rank {r}: {msg}" for r, msgs in enumerate(everyone) for msg in msgs]
    return errors + _fit_problems(comm.allgather(_edge(part)), part["n_particles"], part["n_bonds"])


def summary(part, comm):
    """Counts and the sum of all positions over all ranks (collective), as a dict."""
    pos = part["position"]
    local = pos.sum(axis=0).tolist() if len(pos) else [0.0, 0.0, 0.0]
    sums = comm.allgather(local)
    return {
        "snapshot": part["name"],
        "step": part["step"],
        "time": part["time"],
        "ranks": comm.size,
        "driver": part["driver"],
        "particles": int(comm.allreduce(len(part["id"]))),
        "bonds": int(comm.allreduce(len(part["bond_ids"]))),
        "position_sum": [math.fsum(s[c] for s in sums) for c in range(3)],
    }


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("path", help="output folder, snapshots.h5 or snapshots.xdmf")
    parser.add_argument("--check", action="store_true", help="check slices and connectivity")
    parser.add_argument("--step", type=int, help="snapshot step (default: the last one)")
    parser.add_argument(
        "--no-mpio", action="store_true", help="plain read-only opens even if h5py has MPI-IO"
    )
    args = parser.parse_args(argv[1:])
    comm = world()
    try:
        part = read_slice(args.path, comm, args.step, mpio=not args.no_mpio)
        error = ""
    except (OSError, KeyError) as err:
        text = err.args[0] if isinstance(err, KeyError) and err.args else err
        part, error = None, f"rank {comm.rank}: {text}"
    errors = [e for e in comm.allgather(error) if e]
    if not errors:
        if args.check:
            errors = check_slice(part, comm)
        result = summary(part, comm)
    if comm.rank == 0:
        for e in errors:
            print(f"error: {e}", file=sys.stderr)
        if not errors:
            print(json.dumps(result))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
