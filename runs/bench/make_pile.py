#!/usr/bin/env python3
"""Initial particles of the pile benchmark, written for both codes from one lattice.

A face-centred cubic (FCC) packing of equal spheres (radius R) whose nearest neighbours just
touch (centre distance 2 R + GAP, GAP = 0), each centre jittered by at most JITTER = 0.25 um per
coordinate (uniform, seeded), inside a box closed by five plane walls (floor z = 0 and four
sides; open top), the outermost spheres touching the walls. About half the neighbour pairs
start with an overlap below 0.9 um (a force of at most ~2 sphere weights at E = 1e7 Pa), the
others with a gap below 0.9 um that gravity closes at once: the pile is dense and contact-rich
(12 contacts per interior sphere, ~6 contact pairs per sphere) from the first step on, and
settles under its own weight during the timed steps.

Writes, into OUT_DIR:
  pile_particles.csv  stalkdem [[particle_file]] (header x,y,z,radius,id; metres)
  pile.data           LIGGGHTS read_data file (atom_style granular: id type diameter density x y z)
  pile_box.txt        the wall positions (metres), for reference

Usage: python3 make_pile.py OUT_DIR [--cells NX NY NZ]
Default 16 x 16 x 20 FCC cells = 20,480 spheres, box 90.6 x 90.6 mm, bed height ~113 mm.
Only the Python standard library is used.
"""
import argparse
import math
import os
import random

R = 0.002          # m, sphere radius
RHO = 250.0        # kg/m^3, as the drum reference case
GAP = 0.0          # m, surface gap between nearest neighbours (and to the walls): touching
JITTER = 0.25e-6   # m, max |displacement| per coordinate
SEED = 20240611


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir")
    ap.add_argument("--cells", nargs=3, type=int, default=[16, 16, 20], metavar=("NX", "NY", "NZ"))
    args = ap.parse_args()
    nx, ny, nz = args.cells

    d = 2.0 * R + GAP              # nearest-neighbour centre distance
    a = math.sqrt(2.0) * d         # FCC cubic cell edge
    rng = random.Random(SEED)
    lo = R + GAP                   # the first layer's centres stand GAP off the walls
    pts = []
    # z-major, then y, then x: neighbouring ids are neighbours in space (good locality in both codes)
    for k in range(2 * nz):
        for j in range(2 * ny):
            for i in range(2 * nx):
                # half-cell grid index (i, j, k) is an FCC site when i + j + k is even
                if (i + j + k) % 2:
                    continue
                x = lo + 0.5 * a * i + rng.uniform(-JITTER, JITTER)
                y = lo + 0.5 * a * j + rng.uniform(-JITTER, JITTER)
                z = lo + 0.5 * a * k + rng.uniform(-JITTER, JITTER)
                pts.append((x, y, z))
    # walls: one GAP beyond the outermost sites' surfaces
    xhi = lo + 0.5 * a * (2 * nx - 1) + R + GAP
    yhi = lo + 0.5 * a * (2 * ny - 1) + R + GAP
    ztop = lo + 0.5 * a * (2 * nz - 1) + R

    os.makedirs(args.out_dir, exist_ok=True)
    with open(os.path.join(args.out_dir, "pile_particles.csv"), "w") as f:
        f.write("# pile benchmark: %d spheres, FCC, written by runs/bench/make_pile.py\n" % len(pts))
        f.write("x,y,z,radius,id\n")
        for n, (x, y, z) in enumerate(pts, start=1):
            f.write("%.17g,%.17g,%.17g,%.17g,%d\n" % (x, y, z, R, n))
    with open(os.path.join(args.out_dir, "pile.data"), "w") as f:
        f.write("LIGGGHTS data file: pile benchmark, written by runs/bench/make_pile.py\n\n")
        f.write("%d atoms\n1 atom types\n\n" % len(pts))
        # the LIGGGHTS simulation box: 5 mm beyond the walls, tall enough for the pile
        f.write("%.17g %.17g xlo xhi\n" % (-0.005, xhi + 0.005))
        f.write("%.17g %.17g ylo yhi\n" % (-0.005, yhi + 0.005))
        f.write("%.17g %.17g zlo zhi\n\n" % (-0.005, ztop + 0.02))
        f.write("Atoms\n\n")
        for n, (x, y, z) in enumerate(pts, start=1):
            f.write("%d 1 %.17g %.17g %.17g %.17g %.17g\n" % (n, 2.0 * R, RHO, x, y, z))
    with open(os.path.join(args.out_dir, "pile_box.txt"), "w") as f:
        f.write("particles %d\nxlo 0\nxhi %.17g\nylo 0\nyhi %.17g\nzlo 0\ntop_of_bed %.17g\n"
                % (len(pts), xhi, yhi, ztop))
    print("%d spheres; walls x = 0 .. %.9g m, y = 0 .. %.9g m, floor z = 0; bed top %.6g m"
          % (len(pts), xhi, yhi, ztop))


if __name__ == "__main__":
    main()
