#!/usr/bin/env bash
# `stalkdem check` on the demo deck: particle and bond counts, the critical time step and the
# chosen step as a fraction of it, against values computed here from the deck's numbers:
#  - particles: the 30 x 4 x 4 lattice plus the impactor = 481;
#  - bonds: pairs of lattice sites (4 mm spacing) whose contact spheres (4 mm radius) overlap,
#    i.e. centre distance < 8 mm, counted in exact integer arithmetic (4160);
#  - Rayleigh step (Ning & Thornton; Li et al. 2005): pi R sqrt(rho/G) / (0.1631 nu + 0.8766),
#    G = E / (2 (1 + nu)), the smallest over the two materials' particles;
#  - bond step: 2 / sqrt(2 sum k / m) (Verlet stability with Gershgorin's bound) of an interior
#    lattice particle with all 26 neighbours bonded; translation k = max(S_n, S_t) A per bond,
#    rotation k = max(S_n J / 2, S_t J) + S_t A arm^2 per bond, arm = half the centre distance,
#    A = pi R_B^2, J = pi R_B^4 / 2, m = rho 4/3 pi r^3, I = 2/5 m r^2;
#  - fraction = dt / min(Rayleigh, bond).
# The printed values have 6 significant digits (fraction: 4 decimals): tolerance 2e-5 relative
# (fraction 1e-4 absolute).
# Usage: check_counts.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$src/runs/demo/beam_impact.toml" "$tmp/deck.toml"

if ! "$exe" check "$tmp/deck.toml" >"$tmp/report" 2>"$tmp/stderr"; then
    echo "FAIL: check exited non-zero"
    cat "$tmp/stderr"
    exit 1
fi
cat "$tmp/report"

/usr/bin/python3 - "$tmp/report" <<'EOF'
import math, re, sys
report = open(sys.argv[1]).read()

def grab(pattern):
    m = re.search(pattern, report, re.M)
    if not m:
        sys.exit("FAIL: report lacks %r" % pattern)
    return m.groups()

num = r"([0-9.eE+-]+)"
particles, = grab(r"^particles\s+(\d+)")
bonds, = grab(r"^bonds\s+(\d+)")
crit, rayl, bond = grab(r"^critical dt\s+%s s \(Rayleigh %s s, bonds %s s\)" % (num, num, num))
dt, frac = grab(r"^time step\s+%s s = %s of critical" % (num, num))
steps, = grab(r"^steps\s+(\d+)")

# Values from runs/demo/beam_impact.toml, restated here.
nx, ny, nz = 30, 4, 4
spacing_mm, contact_mm = 4, 4
skin = dict(E=8.288e9, nu=0.3, rho=1000.0, r=2e-3)
steel = dict(E=2.1e11, nu=0.3, rho=7850.0, r=8e-3)
S_n, S_t, R_B = 5.5e9, 5.5e8, 1.1e-3
dt_deck, duration = 1e-6, 2.5e-3

want_particles = nx * ny * nz + 1
sites = [(i, j, k) for k in range(nz) for j in range(ny) for i in range(nx)]
limit2 = (2 * contact_mm) ** 2
want_bonds = 0
for a in range(len(sites)):
    for b in range(a + 1, len(sites)):
        d2 = sum((sites[a][c] - sites[b][c]) ** 2 for c in range(3)) * spacing_mm ** 2
        want_bonds += d2 < limit2

def rayleigh(m):
    G = m["E"] / (2 * (1 + m["nu"]))
    return math.pi * m["r"] * math.sqrt(m["rho"] / G) / (0.1631 * m["nu"] + 0.8766)

want_rayleigh = min(rayleigh(skin), rayleigh(steel))

A = math.pi * R_B ** 2
J = 0.5 * math.pi * R_B ** 4
mass = skin["rho"] * 4.0 / 3.0 * math.pi * skin["r"] ** 3
inertia = 0.4 * mass * skin["r"] ** 2
offsets = [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)]
k_t = sum(max(S_n, S_t) * A for _ in offsets)
k_r = 0.0
for o in offsets:
    arm = 0.5 * spacing_mm * 1e-3 * math.sqrt(sum(c * c for c in o))
    k_r += max(S_n * J / 2, S_t * J) + S_t * A * arm ** 2
want_bond = min(2 / math.sqrt(2 * k_t / mass), 2 / math.sqrt(2 * k_r / inertia))
want_crit = min(want_rayleigh, want_bond)

failures = []
def check(name, got, want, rel=None, abs_tol=None):
    got = float(got)
    ok = abs(got - want) <= (abs_tol if abs_tol is not None else rel * abs(want))
    print("%-4s %-10s got %.6g want %.6g" % ("ok" if ok else "FAIL", name, got, want))
    if not ok:
        failures.append(name)

check("particles", particles, want_particles, abs_tol=0)
check("bonds", bonds, want_bonds, abs_tol=0)
check("rayleigh", rayl, want_rayleigh, rel=2e-5)
check("bond_dt", bond, want_bond, rel=2e-5)
check("critical", crit, want_crit, rel=2e-5)
check("dt", dt, dt_deck, rel=1e-9)
check("fraction", frac, dt_deck / want_crit, abs_tol=1e-4)
check("steps", steps, round(duration / dt_deck), abs_tol=0)
if failures:
    sys.exit("FAIL: " + ", ".join(failures))
EOF
