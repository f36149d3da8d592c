"""The paper's three fracture tests as stalkdem decks, generated from one parameter set.

Zhang et al. (2020), BioResources 15(4) 9337-9350: impact fracture (pendulum), three-point
bending (150 mm specimen, 60 mm span) and compression (40 mm specimen between plates) of
specimens from internodes 2, 4, 6 and 8 (Table 2). Every specimen is cut from one stalk
description (runs/paper/data/material_inputs.csv, see INPUTS.md) by the [[stalk]] builder;
STALK_MODEL.md explains every choice made here.

A parameter set is a flat dict (see table1_parameters()); cases.deck(case, params, res) returns
the deck text. Nothing here runs a simulation (suite.py does).
"""

import csv
import math
import os
import sys
from dataclasses import dataclass

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))

import observables  # noqa: E402
DATA = os.path.join(HERE, "data")
GEOMETRY = os.path.join(HERE, "..", "geometry")

NODES = (2, 4, 6, 8)
TESTS = ("impact", "bending", "compression")
FIRST_UPPER_INTERNODE = 6  # paper: the ear grows from node 5; internodes 6-10 are "upper"


def section_of(node):
    return "lower" if node < FIRST_UPPER_INTERNODE else "upper"


def read_inputs(path=os.path.join(DATA, "material_inputs.csv")):
    """{(quantity, material): float value} from the literature inputs (INPUTS.md)."""
    with open(path, newline="") as f:
        return {(r["quantity"], r["material"]): float(r["value"]) for r in csv.DictReader(f)}


def read_specimen_numbers(path=os.path.join(DATA, "specimens_and_tests.csv")):
    with open(path, newline="") as f:
        return {r["quantity"]: float(r["value"]) for r in csv.DictReader(f)}


def read_table1(path=os.path.join(DATA, "table1_bond_parameters.csv")):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def table2_rows(path=os.path.join(DATA, "table2_results.csv")):
    """Table 2 as transcribed: a row per node and replicate, test and EDEM values."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@dataclass(frozen=True)
class Case:
    test: str      # impact | bending | compression
    node: int      # internode number of Table 2 (2, 4, 6, 8)
    replicate: int  # 1..3; with Resolution.replicate_scatter, replicates differ in diameter

    @property
    def name(self):
        return f"{self.test}_node{self.node}_r{self.replicate}"


def all_cases(replicates=(1,), nodes=NODES, tests=TESTS):
    return [Case(t, n, r) for t in tests for n in nodes for r in replicates]


# ---------------------------------------------------------------------------------------------
# Parameter sets


# Bond parameter rows: the three materials' rows of Table 1, and the two skin-pulp pairs. Table 1
# prints the pulp values for both skin-pulp pairs; a set may give a pair its own value of any
# property (e.g. rb_lower_pulp), and takes the parent row's for the rest, so a set without pair
# keys writes the paper's decks unchanged.
MATERIAL_ROWS = ("lower", "upper", "pulp")
PAIR_ROWS = {"lower_pulp": "pulp", "upper_pulp": "pulp"}
BOND_KEYS = ("kn", "ks", "sn", "ss", "rb", "gf")


def bond_row(p, row):
    """{kn, ks, sn, ss, rb, gf} of bond row `row` of set `p` (gf None in a brittle set)."""
    parent = PAIR_ROWS.get(row, row)
    return {k: p.get(f"{k}_{row}", p.get(f"{k}_{parent}")) for k in BOND_KEYS}


def table1_parameters():
    """The paper's parameters as printed: Table 1 bonds, 1.1 mm disks, 4 / 6 mm contact radii.

    Keys kn_<m>, ks_<m>, sn_<m>, ss_<m>, rb_<m> for m in lower, upper, pulp: the bond normal and
    shear stiffness per unit area (N/m^3), critical normal and shear stress (Pa) and bonded-disk
    radius (m) of bonds between two particles of that material (skin-pulp bonds take the pulp
    values, as in Table 1; lower-upper skin bonds take the upper values, as in Table 1).
    rc_bond / rca_<m>: contact radius at bonding / after bonding (m).
    """
    rows = {(r["material_a"], r["material_b"]): r for r in read_table1()}
    p = {}
    for m, key in (("lower", ("lower_skin", "lower_skin")), ("upper", ("upper_skin", "upper_skin")),
                   ("pulp", ("inner_pulp", "inner_pulp"))):
        r = rows[key]
        p[f"kn_{m}"] = float(r["normal_stiffness_per_area_N_per_m3"])
        p[f"ks_{m}"] = float(r["shear_stiffness_per_area_N_per_m3"])
        p[f"sn_{m}"] = float(r["critical_normal_stress_Pa"])
        p[f"ss_{m}"] = float(r["critical_shear_stress_Pa"])
        p[f"rb_{m}"] = 1.1e-3  # paper: bonded-disk radius 1.1 mm for every bond
        p[f"rca_{m}"] = 6e-3   # paper: contact radius after bonding 6 mm
    p["rc_bond"] = 4e-3        # paper: contact radius at bonding 4 mm
    return p


# Keys of a parameter set that replace material_parameters()' contact Young's moduli (Pa): a
# set calibrated with other contact moduli carries them, so every deck made from it (paper
# tests, crusher) uses the moduli its bonds were calibrated with.
CONTACT_MODULUS_KEYS = ("E_lower", "E_upper", "E_pulp")


def material_parameters(inputs=None, params=None):
    """Contact and mass inputs not in the paper, from INPUTS.md (cited or flagged there); the
    contact moduli of `params` (CONTACT_MODULUS_KEYS) replace INPUTS.md's."""
    i = inputs or read_inputs()
    m = {
        "E_lower": i[("contact_youngs_modulus", "lower_skin")],
        "E_upper": i[("contact_youngs_modulus", "upper_skin")],
        "E_pulp": i[("contact_youngs_modulus", "inner_pulp")],
        "nu_skin": i[("poisson_ratio", "lower_skin")],
        "nu_pulp": i[("poisson_ratio", "inner_pulp")],
        "rho_rind": i[("density", "lower_skin")],
        "rho_pith": i[("density", "inner_pulp")],
        "e_skin_skin": i[("restitution", "skin-skin")],
        "e_skin_pulp": i[("restitution", "skin-pulp")],
        "e_pulp_pulp": i[("restitution", "pulp-pulp")],
        "e_skin_steel": i[("restitution", "skin-steel")],
        "e_pulp_steel": i[("restitution", "pulp-steel")],
        "mu_skin_skin": i[("static_friction", "skin-skin")],
        "mu_skin_pulp": i[("static_friction", "skin-pulp")],
        "mu_pulp_pulp": i[("static_friction", "pulp-pulp")],
        "mu_skin_steel": i[("static_friction", "skin-steel")],
        "mu_pulp_steel": i[("static_friction", "pulp-steel")],
        "mur_stalk": i[("rolling_friction", "skin-skin")],
        "mur_steel": i[("rolling_friction", "skin-steel")],
    }
    m.update({k: float(params[k]) for k in CONTACT_MODULUS_KEYS if k in (params or {})})
    return m


def measured_contact_moduli(path=os.path.join(DATA, "material_inputs.csv")):
    """The `high` column of the contact moduli in data/material_inputs.csv: the measured
    compression moduli of rind (163.39 MPa, both skins) and pith (48.44 MPa) [A24] (Agriculture
    2024 14(11) 2075, doi:10.3390/agriculture14112075)."""
    with open(path, newline="") as f:
        rows = {r["material"]: float(r["high"]) for r in csv.DictReader(f)
                if r["quantity"] == "contact_youngs_modulus"}
    return {"E_lower": rows["lower_skin"], "E_upper": rows["upper_skin"],
            "E_pulp": rows["inner_pulp"]}


def stalk_geometry(inputs=None):
    i = inputs or read_inputs()
    g = {"lengths": [], "long": [], "short": [], "rind": []}
    for n in range(1, 11):
        g["lengths"].append(i[("internode_length", f"internode_{n}")] * 1e-3)
        g["long"].append(i[("long_diameter", f"internode_{n}")] * 1e-3)
        g["short"].append(i[("short_diameter", f"internode_{n}")] * 1e-3)
        g["rind"].append(i[("rind_thickness", f"internode_{n}")] * 1e-3)
    return g


# ---------------------------------------------------------------------------------------------
# Resolution: loading speeds and time-step choices (see rate_study.py and rate_study/rate_study.md)


@dataclass(frozen=True)
class Resolution:
    # m/s of the press while loading (paper: 5 mm/min). 0.5 m/s failed the rate study with
    # the set calibrated on 2026-12-14 (peaks 3 % above those at 0.25 m/s); 0.25 m/s passes.
    bending_speed: float = 0.25
    compression_speed: float = 0.25   # m/s (paper: 10 mm/min)
    bending_travel: float = 8e-3      # m of press travel after first contact
    compression_travel: float = 6e-3  # m
    impact_time: float = 0.012        # s simulated after the hammer reaches the stalk
    dt_fraction: float = 0.44         # of the critical step (decks allow 0.45)
    local_damping: float = 0.2        # quasi-static tests only (Potyondy & Cundall 2004)
    # Diameter factor of replicates 1, 2, 3 (the paper's specimens of a node differ in size; it
    # gives no scatter, so +-3 % is an assumption). None: every replicate is the same specimen.
    replicate_scatter: tuple = None
    # Particle radius (m). Parameter sets are given at the paper's 2 mm (PAPER_RADIUS); another
    # radius rescales them (rescaled_for_radius) so the stalk keeps its continuum properties.
    particle_radius: float = 2e-3
    # m of press travel after the first fracture at which a bending or compression run ends
    # (None: it ends at half the peak, or at the end of its travel). The run then holds every
    # time-series row up to its first fracture as the whole run would, so the first-fracture
    # reading (observables.first_fracture_samples) is the same; the largest load is not.
    stop_after_first_fracture: float = None
    # How a section is filled inside its skin ring ([[stalk]] packing, STALK_MODEL.md):
    # "rings" (every committed deck and result) or "hex_core", whose pulp count follows the
    # section's area where the rings' core jumps with it.
    packing: str = "rings"


PAPER_RADIUS = 2e-3  # m, paper: "particles in the same radius of 2 mm"


def rescaled_for_radius(p, radius, reference=PAPER_RADIUS):
    """The set `p` (given for particles of radius `reference`) for particles of `radius`.

    With every bond length scaled by s = radius / reference (disk radius rb, contact radii at
    and after bonding), a section holds 1/s^2 as many bonds, each of area s^2 times the
    reference: the section's strength (sigma_c rb^2 / R^2) and its fracture energy per crack
    area (G_f rb^2 / R^2) stay as they are. A chain of bonds of stiffness k_n pi rb^2 every 2R
    has the modulus k_n pi rb^2 / (2 R) per bond area, so k_n and k_s scale by 1/s.
    """
    s = radius / reference
    if s == 1.0:
        return p
    q = dict(p)
    for m in MATERIAL_ROWS:
        q[f"rca_{m}"] = p[f"rca_{m}"] * s
    for m in MATERIAL_ROWS + tuple(PAIR_ROWS):
        for key, factor in ((f"rb_{m}", s), (f"kn_{m}", 1 / s), (f"ks_{m}", 1 / s)):
            if key in p:
                q[key] = p[key] * factor
    q["rc_bond"] = p["rc_bond"] * s
    return q


DEFAULT = Resolution()
CALIBRATION = DEFAULT
FULL = Resolution(bending_speed=0.125, compression_speed=0.1, dt_fraction=0.35,
                  replicate_scatter=(1.0, 0.97, 1.03))


# ---------------------------------------------------------------------------------------------
# Deck pieces


def _mm(x):
    return f'"{x * 1e3:.6g} mm"'


def _materials_block(p, m):
    out = []
    for name, E, nu, rho, rca in (
            ("lower_skin", m["E_lower"], m["nu_skin"], m["rho_rind"], p["rca_lower"]),
            ("upper_skin", m["E_upper"], m["nu_skin"], m["rho_rind"], p["rca_upper"]),
            ("inner_pulp", m["E_pulp"], m["nu_pulp"], m["rho_pith"], p["rca_pulp"])):
        out.append(f"""[[materials]]
name = "{name}"
youngs_modulus = {E:.6g}   # Pa, Hertz-Mindlin contact modulus (INPUTS.md)
poisson_ratio = {nu}
density = {rho:.6g}        # kg/m^3 (masses are set per layer by [[stalk]] rind/pith densities)
contact_radius_after = {_mm(rca)}
""")
    out.append("""[[materials]]
name = "steel"
youngs_modulus = 2.08e11  # Pa (INPUTS.md: Chung & Ooi 2011)
poisson_ratio = 0.3
density = 7850
""")
    return "\n".join(out)


def _interactions_block(m, steel_moduli=None):
    """[[interactions]] rows of the stalk materials; `steel_moduli` {material: (E*, G*)} gives
    those stalk-steel rows their own Hertz-Mindlin moduli (the crusher's stiff steel contacts)."""
    skins = ("lower_skin", "upper_skin")
    rows = []
    for a in skins:
        for b in skins:
            if a <= b:
                rows.append((a, b, m["e_skin_skin"], m["mu_skin_skin"], m["mur_stalk"]))
        rows.append((a, "inner_pulp", m["e_skin_pulp"], m["mu_skin_pulp"], m["mur_stalk"]))
        rows.append((a, "steel", m["e_skin_steel"], m["mu_skin_steel"], m["mur_steel"]))
    rows.append(("inner_pulp", "inner_pulp", m["e_pulp_pulp"], m["mu_pulp_pulp"], m["mur_stalk"]))
    rows.append(("inner_pulp", "steel", m["e_pulp_steel"], m["mu_pulp_steel"], m["mur_steel"]))
    def moduli(a, b):
        if b != "steel" or not steel_moduli:
            return ""
        e_star, g_star = steel_moduli[a]
        return (f"effective_youngs_modulus = {e_star:.6g}   # Pa, E* from the measured modulus [A24]\n"
                f"effective_shear_modulus = {g_star:.6g}    # Pa, G*\n")
    return "\n".join(f"""[[interactions]]
materials = ["{a}", "{b}"]
{moduli(a, b)}restitution = {e}
friction = {mu}
rolling_friction = {mur}
""" for a, b, e, mu, mur in rows)


def _bonds_block(p):
    # Which parameter row each pair takes (Table 1: lower-upper skin = upper row; the skin-pulp
    # rows default to the pulp row, bond_row).
    pairs = (("lower_skin", "lower_skin", "lower"), ("upper_skin", "upper_skin", "upper"),
             ("lower_skin", "upper_skin", "upper"), ("lower_skin", "inner_pulp", "lower_pulp"),
             ("upper_skin", "inner_pulp", "upper_pulp"), ("inner_pulp", "inner_pulp", "pulp"))
    out = [f"""[bonding]
contact_radius = {_mm(p["rc_bond"])}
contact_radius_after = {_mm(p["rca_pulp"])}
""" + (f'softening = "{p["softening_law"]}"\n' if "softening_law" in p else "")]
    for a, b, m in pairs:
        r = bond_row(p, m)
        out.append(f"""[[bonds]]
materials = ["{a}", "{b}"]
normal_stiffness = {r["kn"]:.6g}
shear_stiffness = {r["ks"]:.6g}
critical_normal_stress = {r["sn"]:.6g}
critical_shear_stress = {r["ss"]:.6g}
disk_radius = {_mm(r["rb"])}
""" + (f"fracture_energy = {r['gf']:.6g}\n" if softening(p) else ""))
    return "\n".join(out)


def softening(p):
    """True when the set gives bond fracture energies gf_<m> (J/m^2): the decks then use the
    softening bond (a bond yields at its critical stress and breaks after dissipating gf A)."""
    return any(p.get(f"gf_{m}", 0.0) > 0 for m in ("lower", "upper", "pulp"))


def specimen_scale(test, node, geometry, numbers):
    """Axis factors that give each section's specimens the paper's mean ellipse axes.

    The stalk description gives internode-to-internode variation; the paper gives the mean
    long and short diameters of the lower and upper bending and compression samples. Scaling
    the two internodes of a section by the same factors keeps their ratio and sets their mean.
    Impact specimens are cut as described (the paper gives no impact sample size).
    """
    if test == "impact":
        return 1.0, 1.0
    nodes = (2, 4) if node < FIRST_UPPER_INTERNODE else (6, 8)
    sec = section_of(node)
    want_long = numbers[f"{test}_{sec}_long_diameter"] * 1e-3
    want_short = numbers[f"{test}_{sec}_short_diameter"] * 1e-3
    mean_long = sum(geometry["long"][n - 1] for n in nodes) / 2
    mean_short = sum(geometry["short"][n - 1] for n in nodes) / 2
    return want_long / mean_long, want_short / mean_short


def _stalk_block(case, geometry, numbers, length, origin, axis, long_axis, res, m, group):
    sl, ss = _replicate_scale(case, geometry, numbers, res)
    vec = lambda v: "[" + ", ".join(_mm(x) for x in v) + "]"
    num = lambda v: "[" + ", ".join(f"{x:g}" for x in v) + "]"
    return f"""[[stalk]]   # specimen of internode {case.node} (STALK_MODEL.md)
radius = {_mm(res.particle_radius)}             # paper: particles of radius 2 mm
internode_lengths = {vec(geometry["lengths"])}
long_diameters = {vec(geometry["long"])}
short_diameters = {vec(geometry["short"])}
skin_thickness = {_mm(geometry["rind"][case.node - 1])}
rind_density = {m["rho_rind"]:.6g}
pith_density = {m["rho_pith"]:.6g}
lower_skin = "lower_skin"
upper_skin = "upper_skin"
pulp = "inner_pulp"
internode = {case.node}
length = {_mm(length)}
axes_scale = [{sl:.6f}, {ss:.6f}]
{_packing_line(res)}origin = {vec(origin)}
axis = {num(axis)}
long_axis = {num(long_axis)}
group = "{group}"
"""


def _packing_line(res):
    """The [[stalk]] packing key, written only when it is not the default rings (so the
    committed decks stay byte for byte what they were)."""
    return "" if res.packing == "rings" else f'packing = "{res.packing}"\n'


def _replicate_scale(case, geometry, numbers, res):
    sl, ss = specimen_scale(case.test, case.node, geometry, numbers)
    f = res.replicate_scatter[case.replicate - 1] if res.replicate_scatter else 1.0
    return sl * f, ss * f


def _section_axes(case, geometry, numbers, res):
    sl, ss = _replicate_scale(case, geometry, numbers, res)
    return geometry["long"][case.node - 1] * sl, geometry["short"][case.node - 1] * ss


def bond_stiffness(kn, rb):
    """Normal stiffness (N/m) of a bond of stiffness per area `kn` on a disk of radius `rb`."""
    return kn * math.pi * rb ** 2


def bond_dt(kn, rb, mass, partners=10):
    """Bond-limited step estimate (s), 2 / sqrt(2 x partners x k / m), of a particle of `mass`
    held by bonds of normal stiffness k (bond_stiffness). About 26 bond partners within 8 mm
    each pull along their own direction: sum k ~ 10 k."""
    return 2.0 / math.sqrt(2 * partners * bond_stiffness(kn, rb) / mass)


def _dt(p, m, res):
    """A time step below res.dt_fraction of the critical step, estimated like stalkdem does.

    stalkdem checks it again (max_dt_fraction) and refuses a step that is too large.
    """
    r = res.particle_radius
    # Smallest particle mass: an upper skin particle of the thinnest specimen is about
    # rho_rind * (rind ring area / particles) * layer; bound it below by 30 % of a solid
    # sphere of rind density.
    mass = 0.3 * m["rho_rind"] * 4.0 / 3.0 * math.pi * r ** 3
    rows = [bond_row(p, row) for row in MATERIAL_ROWS + tuple(PAIR_ROWS)]
    dt_bond = min(bond_dt(r["kn"], r["rb"], mass) for r in rows)
    rho = mass / (4.0 / 3.0 * math.pi * r ** 3)
    G = max(m["E_lower"], m["E_upper"], m["E_pulp"]) / (2 * (1 + m["nu_skin"]))
    dt_rayleigh = math.pi * r * math.sqrt(rho / G) / (0.1631 * m["nu_skin"] + 0.8766)
    return res.dt_fraction * min(dt_bond, dt_rayleigh)


def _header(title, dt, duration, damping, interval):
    return f"""title = "{title}"

[simulation]
dt = {dt:.4g}
duration = {duration:.6g}
gravity = [0, 0, -9.81]
skin = "0.4 mm"
local_damping = {damping}
max_dt_fraction = 0.45

[output]
snapshot_interval = 0      # first and last state: material map and fracture picture
timeseries_interval = {interval:.4g}
progress_interval = 60
checkpoint_wall_interval = 0
checkpoint_at_end = false
"""


def _stop_block(min_peak, speed, res):
    """End the run once the press load has stayed below half its peak for 0.5 mm of travel,
    or, with res.stop_after_first_fracture, that travel after the first fracture (armed at the
    first-fracture reading's 10 N, so it never stops before the reading has seen its drop)."""
    if res.stop_after_first_fracture is not None:
        travel = res.stop_after_first_fracture
        return f"""[stop]
body = "press"
direction = [0, 0, 1]
min_peak = {observables.FIRST_FRACTURE_ARM:g}      # N
first_fracture_drop = {observables.FIRST_FRACTURE_DROP:g}
hold_time = {travel / speed:.6g}  # s: {travel * 1e3:g} mm of press travel
"""
    return f"""[stop]
body = "press"
direction = [0, 0, 1]
min_peak = {min_peak:g}      # N
fraction = 0.5
hold_time = {0.5e-3 / speed:.6g}  # s: 0.5 mm of press travel
"""


def _body(name, stl, motion_lines=""):
    return f"""[[bodies]]
name = "{name}"
material = "steel"
{motion_lines}[[bodies.meshes]]
file = "{os.path.join(GEOMETRY, stl)}"
unit = "mm"
"""


def bending_deck(case, p, m, geometry, numbers, res):
    """150 mm specimen along x on the 10 mm rods 60 mm apart, short axis vertical (it rests on
    its flatter side); the press rod (bottom 22 mm above the supports) approaches at 0.5 m/s
    and loads at res.bending_speed."""
    long_d, short_d = _section_axes(case, geometry, numbers, res)
    length = numbers["bending_sample_length"] * 1e-3
    z0 = 0.5 * short_d + 0.05e-3
    gap = 22e-3 - short_d - 0.05e-3 - 0.3e-3  # approach until 0.3 mm above the specimen
    t_approach = max(gap, 0) / 0.5
    duration = t_approach + 0.3e-3 / res.bending_speed + res.bending_travel / res.bending_speed
    dt = _dt(p, m, res)
    v = res.bending_speed
    motion = (f'motion = "translation"\nvelocity_table = [[0.0, 0, 0, -0.5], '
              f'[{t_approach:.6g}, 0, 0, -0.5], [{t_approach + 1e-4:.6g}, 0, 0, {-v:.6g}]]\n')
    return "\n".join([
        _header(f"Three-point bending, internode {case.node} (paper Fig. 8)", dt, duration,
                res.local_damping, duration / 800),
        _materials_block(p, m), _interactions_block(m), _bonds_block(p),
        _stalk_block(case, geometry, numbers, length, (-0.5 * length, 0, z0), (1, 0, 0),
                     (0, 1, 0), res, m, "specimen"),
        _body("support_left", "bending_support_left.stl"),
        _body("support_right", "bending_support_right.stl"),
        _body("press", "bending_press.stl", motion),
        _stop_block(10.0, v, res),
    ])


def compression_deck(case, p, m, geometry, numbers, res):
    """40 mm specimen along x on the lower plate, short axis vertical; the upper plate (25 mm
    above) approaches at 0.5 m/s and loads at res.compression_speed."""
    long_d, short_d = _section_axes(case, geometry, numbers, res)
    length = numbers["compression_sample_length"] * 1e-3
    z0 = 0.5 * short_d + 0.05e-3
    gap = 25e-3 - short_d - 0.05e-3 - 0.3e-3
    t_approach = max(gap, 0) / 0.5
    v = res.compression_speed
    duration = t_approach + 0.3e-3 / v + res.compression_travel / v
    dt = _dt(p, m, res)
    motion = (f'motion = "translation"\nvelocity_table = [[0.0, 0, 0, -0.5], '
              f'[{t_approach:.6g}, 0, 0, -0.5], [{t_approach + 1e-4:.6g}, 0, 0, {-v:.6g}]]\n')
    return "\n".join([
        _header(f"Compression between plates, internode {case.node} (paper Fig. 9)", dt,
                duration, res.local_damping, duration / 800),
        _materials_block(p, m), _interactions_block(m), _bonds_block(p),
        _stalk_block(case, geometry, numbers, length, (-0.5 * length, 0, z0), (1, 0, 0),
                     (0, 1, 0), res, m, "specimen"),
        _body("plate_lower", "compression_lower.stl"),
        _body("press", "compression_upper.stl", motion),
        _stop_block(50.0, v, res),
    ])


# Pendulum (runs/geometry/README.md, section 1): m = 2.18623 kg, centre of mass 0.31033 m below
# the pivot, I = 0.249533 kg m^2 about it; hanging, its striking face (normal +y) is at
# y = +20 mm and spans 380-430 mm below the pivot (pivot z = 445 mm).
HAMMER_MASS = 2.18623
HAMMER_COM = 0.31033
HAMMER_INERTIA = 0.249533
RELEASE_DEG = 120.0  # assumed release angle from the hanging position (geometry README)
G = 9.81


def impact_deck(case, p, m, geometry, numbers, res):
    """Vertical specimen of internode `node`: 30 mm in the clamp bore (held: the particles below
    the clamp face are fixed) and 60 mm above it; the hammer swings from 120 deg and strikes
    40 mm above the clamp. It starts 1.5 deg before the touch with the speed it has there."""
    long_d, short_d = _section_axes(case, geometry, numbers, res)
    length = 90e-3
    # Head face at y = 20 mm when hanging; its lowest edge, 430 mm below the pivot, meets the
    # specimen surface (y = -short/2) where 20 mm + 430 mm sin(theta) = -short/2 - 0.5 mm.
    theta_touch = math.asin((-0.5 * short_d - 0.5e-3 - 20e-3) / 0.430)
    theta0 = theta_touch - math.radians(1.5)
    omega0 = math.sqrt(2 * HAMMER_MASS * G * HAMMER_COM *
                       (math.cos(theta0) - math.cos(math.radians(RELEASE_DEG))) / HAMMER_INERTIA)
    t_touch = math.radians(1.5) / omega0
    duration = t_touch + res.impact_time
    dt = _dt(p, m, res)
    motion = (f'motion = "pivot"\naxis_point = [0, 0, "445 mm"]\naxis = [1, 0, 0]\n'
              f'density = 7850\nangle_deg = {math.degrees(theta0):.6f}\n'
              f'angular_velocity = {omega0:.6f}\n')
    clamp = """[[motion]]   # the clamp holds the 30 mm in the bore rigidly
region_min = ["-20 mm", "-20 mm", "-40 mm"]
region_max = ["20 mm", "20 mm", "-2 mm"]
fix = ["translation", "rotation"]
"""
    return "\n".join([
        _header(f"Pendulum impact, internode {case.node} (paper Fig. 1 and 5)", dt, duration,
                0.0, duration / 600),
        _materials_block(p, m), _interactions_block(m), _bonds_block(p),
        _stalk_block(case, geometry, numbers, length, (0, 0, -30e-3), (0, 0, 1), (1, 0, 0), res,
                     m, "specimen"),
        clamp,
        _body("hammer", "impact_tester_hammer.stl", motion),
    ])


def deck(case, params, res=DEFAULT, materials=None, geometry=None, numbers=None):
    """Deck text of one case for one parameter set (table1_parameters() keys)."""
    m = materials or material_parameters(params=params)
    g = geometry or stalk_geometry()
    n = numbers or read_specimen_numbers()
    make = {"impact": impact_deck, "bending": bending_deck, "compression": compression_deck}
    params = rescaled_for_radius(params, res.particle_radius)
    text = make[case.test](case, params, m, g, n, res)
    if softening(params):
        text = text.replace("[simulation]\n", '[simulation]\nbond_model = "softening_bond"\n', 1)
    return text


def write_decks(out_dir, params, res=DEFAULT):
    """The 12 decks of Table 2 (one specimen per node and test) with STL paths relative to
    `out_dir`, so they run from a checkout: stalkdem run DIR/bending_node2.toml. The time step
    in them is the estimate of _dt(); runner.py sets 0.44 of stalkdem's critical step."""
    os.makedirs(out_dir, exist_ok=True)
    rel = os.path.relpath(GEOMETRY, out_dir)
    for c in all_cases():
        text = deck(c, params, res).replace(f'"{GEOMETRY}{os.sep}', f'"{rel}{os.sep}')
        with open(os.path.join(out_dir, f"{c.test}_node{c.node}.toml"), "w") as f:
            f.write(text)


if __name__ == "__main__":
    import argparse
    import json

    ap = argparse.ArgumentParser(description="write the Table 2 decks for one parameter set")
    ap.add_argument("--out", required=True, help="folder for the 12 decks")
    ap.add_argument("--params", help="JSON with 'deck_parameters' (default: Table 1 as printed)")
    a = ap.parse_args()
    p = table1_parameters()
    if a.params:
        with open(a.params) as f:
            p = json.load(f)["deck_parameters"]
    write_decks(a.out, p)
