#!/usr/bin/python3
"""Plot a run's timeseries.csv: energies (J) and bond counts against time.

    /usr/bin/python3 postproc/plot_timeseries.py out/demo            # writes out/demo/energy.png
    /usr/bin/python3 postproc/plot_timeseries.py out/demo -o fig.png
"""

import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")  # batch jobs have no display
import matplotlib.pyplot as plt  # noqa: E402

ENERGIES = ["kinetic_translational", "kinetic_rotational", "potential", "contact_elastic",
            "bond_elastic", "dissipated", "external_work", "energy_balance"]


def read(path):
    """Columns of timeseries.csv as lists of floats, keyed by header name."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no data rows")
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="output folder of a run (or its timeseries.csv)")
    ap.add_argument("-o", "--output", help="image file (default: <run>/energy.png)")
    args = ap.parse_args(argv)
    path = args.run if args.run.endswith(".csv") else os.path.join(args.run, "timeseries.csv")
    try:
        data = read(path)
    except (OSError, ValueError, KeyError) as e:
        print(f"plot_timeseries: {e}", file=sys.stderr)
        return 1
    t = [x * 1e3 for x in data["time"]]
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 7))
    for k in ENERGIES:
        ax1.plot(t, data[k], label=k.replace("_", " "), lw=2 if k == "energy_balance" else 1)
    ax1.set_ylabel("energy (J)")
    ax1.legend(fontsize=8, ncol=2)
    ax1.grid(alpha=0.3)
    ax2.plot(t, data["bonds_intact"], label="bonds intact")
    ax2.plot(t, data["bonds_broken"], label="bonds broken")
    ax2.plot(t, data["contacts"], label="contacts")
    ax2.set_xlabel("time (ms)")
    ax2.set_ylabel("count")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    out = args.output or os.path.join(os.path.dirname(path) or ".", "energy.png")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
