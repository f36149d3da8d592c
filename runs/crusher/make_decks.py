#!/usr/bin/python3
"""Writes the 9RS-60 crusher decks: crusher_full.toml (the paper's validation run: six whole
1700 mm stalks fed into the hammer crusher at 1600 rpm) and crusher_smoke.toml (one 150 mm root
piece, seconds of run time, for ctest and the time-step study).

    /usr/bin/python3 runs/crusher/make_decks.py                  # both decks into runs/crusher/
    /usr/bin/python3 runs/crusher/make_decks.py --which full --rpm 1280 --out out/variant

Everything is generated from one parameter set, the calibrated softening-bond stalk
(runs/paper/calibrated_parameters.json), through the deck blocks of runs/paper/cases.py, and
from the crusher geometry of runs/geometry (README section 4; every machine dimension there is
an assumption). Hammers and their pins come from runs/fixtures/make_crusher_deck.py. README.md
next to this file lists every assumption; the defaults of main() are documented in --help.

Nothing here runs a simulation: sensitivity.py and dt_study.py use deck_text() for variants.
"""

import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
GEOMETRY = os.path.join(REPO, "runs", "geometry")
sys.path.insert(0, os.path.join(REPO, "runs", "paper"))
sys.path.insert(0, os.path.join(REPO, "runs", "fixtures"))

import cases  # noqa: E402
import cli_args  # noqa: E402
import make_crusher_deck as fixture  # noqa: E402

# The calibrated softening-bond set of the paper tests (runs/paper/STALK_MODEL.md).
CALIBRATED = os.path.join(REPO, "runs", "paper", "calibrated_parameters.json")

# Chute footprint (runs/geometry/README.md section 4: inlet -100 < x < 100 mm, the chamber's
# full width -150 < y < 150 mm) and the clearance a stalk must keep to its walls and neighbours.
CHUTE_X_MM = (-100.0, 100.0)
CHUTE_Y_MM = (-150.0, 150.0)
CLEARANCE_MM = 5.0
# Hammer mid-planes (y, mm) and plate thickness (geometry README): only stalk parts within
# these slabs meet a hammer; elsewhere they meet the discs (y = 0, +-70, +-140 mm) and pins.
HAMMER_HALF_THICKNESS_MM = 4.0
# Release plane of [feed]: the chamber mouth, 10 mm above the chamber top (z = 300 mm) and 20 mm
# above the hammer tip circle (r = 290 mm); held particles are inert, so it must not be lower.
RELEASE_Z_MM = 310.0
RESTITUTION_MAX = 0.99  # --restitution-scale > 1 must not give a coefficient >= 1


def calibrated_parameters(path=CALIBRATED):
    with open(path) as f:
        return json.load(f)["deck_parameters"]


# Steel's contact constants (runs/paper/data/material_inputs.csv: Chung & Ooi 2011).
STEEL_E, STEEL_NU = 2.08e11, 0.3
CONTACT_MODULI = ("stiff-steel", "measured", "calibration")


def steel_pair_moduli(m, measured, contact_scale=1.0):
    """Hertz-Mindlin E* and G* (Pa) of each stalk material against steel from the measured
    compression moduli [A24] (x contact_scale) and the Poisson ratios of `m`: E* = 1 / ((1 -
    nu^2) / E + (1 - nu_s^2) / E_s), G* = 1 / ((2 - nu) / G + (2 - nu_s) / G_s)."""
    out = {}
    for mat, e_key, nu_key in (("lower_skin", "E_lower", "nu_skin"),
                               ("upper_skin", "E_upper", "nu_skin"),
                               ("inner_pulp", "E_pulp", "nu_pulp")):
        e, nu = measured[e_key] * contact_scale, m[nu_key]
        g, g_s = e / (2 * (1 + nu)), STEEL_E / (2 * (1 + STEEL_NU))
        out[mat] = (1 / ((1 - nu * nu) / e + (1 - STEEL_NU ** 2) / STEEL_E),
                    1 / ((2 - nu) / g + (2 - STEEL_NU) / g_s))
    return out


def scaled_materials(contact_scale=1.0, friction_scale=1.0, restitution_scale=1.0,
                     contact_moduli="stiff-steel", params=None):
    """cases.material_parameters() with the stalk contact moduli, every static friction
    coefficient (stalk-stalk and stalk-steel) and every restitution coefficient scaled
    (restitution clipped to RESTITUTION_MAX). Rolling friction and Poisson ratios are kept.

    contact_moduli:
    - "stiff-steel" (the default): the paper decks' softened stalk moduli (2.2e7 / 2.0e7 /
      2.0e6 Pa, INPUTS.md), with which the bonds were calibrated, between stalk particles;
      stalk-steel contacts get the E* and G* of the measured compression moduli (deck_text gives
      them to cases._interactions_block, steel_pair_moduli). With softened moduli against steel,
      fragments pressed against the chamber wall by their centrifugal load (48 m/s on r = 0.3 m:
      ~8000 g) overlap it by more than their radius and leave through the shell (80 of 5862
      particles outside the chamber 0.09 s into a 200 mm sensitivity case).
    - "measured": the measured moduli for every stalk contact. The calibrated stalk is then
      another stalk: its compression peaks rise 1.0-8.1 fold (README, "Contact moduli").
    - "calibration": the paper decks' values everywhere.
    "The paper decks' moduli" are those the parameter set `params` carries (cases.
    CONTACT_MODULUS_KEYS: a set calibrated with other contact moduli), else INPUTS.md's.
    The time step does not change: the bonds set it (Rayleigh step 1.8e-5 s with the measured
    moduli)."""
    m = dict(cases.material_parameters(params=params))
    if contact_moduli == "measured":
        m.update(cases.measured_contact_moduli())
    elif contact_moduli not in CONTACT_MODULI:
        raise ValueError(f"contact_moduli: expected one of {CONTACT_MODULI}, got {contact_moduli!r}")
    for k in ("E_lower", "E_upper", "E_pulp"):
        m[k] *= contact_scale
    for k in [k for k in m if k.startswith("mu_")]:
        m[k] *= friction_scale
    for k in [k for k in m if k.startswith("e_")]:
        m[k] = min(m[k] * restitution_scale, RESTITUTION_MAX)
    # 12 significant digits: 0.28 x 1.2 is written 0.336, not 0.33599999999999997.
    return {k: float(f"{v:.12g}") for k, v in m.items()}


def rind_thickness_list(g):
    """skin_thickness of a whole stalk: one value per internode (INPUTS.md: 1.6 mm at
    internode 1 to 0.85 mm at 10), so each internode's skin particles weigh its own rind."""
    return "[" + ", ".join(cases._mm(t) for t in g["rind"]) + "]"


def grid_positions(xs_mm, ys_mm):
    """Stalk centres (x, y) in mm, x-major; the long axis alternates like a chessboard: along
    x where (column + row) is even, along y where it is odd, so neighbours differ."""
    out = []
    for i, x in enumerate(xs_mm):
        for j, y in enumerate(ys_mm):
            out.append((x, y, (1, 0, 0) if (i + j) % 2 == 0 else (0, 1, 0)))
    return out


def check_layout(stalks, long_mm, short_mm):
    """Fails if a stalk of section long x short (mm) leaves less than CLEARANCE_MM to a chute
    wall or to another stalk; returns the smallest clearance (mm)."""
    boxes = []
    for x, y, la in stalks:
        hx, hy = (long_mm / 2, short_mm / 2) if la[0] else (short_mm / 2, long_mm / 2)
        boxes.append((x - hx, x + hx, y - hy, y + hy))
    gaps = []
    for b in boxes:
        gaps += [b[0] - CHUTE_X_MM[0], CHUTE_X_MM[1] - b[1], b[2] - CHUTE_Y_MM[0],
                 CHUTE_Y_MM[1] - b[3]]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            gaps.append(max(b[0] - a[1], a[0] - b[1], b[2] - a[3], a[2] - b[3]))
    smallest = min(gaps)
    if smallest < CLEARANCE_MM:
        raise ValueError(f"stalk layout leaves {smallest:.1f} mm (< {CLEARANCE_MM} mm) to a chute "
                         f"wall or a neighbouring stalk")
    return smallest


def hammer_overlap_mm(y_mm, half_width_mm):
    """Width (mm) of a stalk spanning y +- half_width that lies in some hammer's slab."""
    lo, hi = y_mm - half_width_mm, y_mm + half_width_mm
    return sum(max(0.0, min(hi, yh + HAMMER_HALF_THICKNESS_MM) -
                   max(lo, yh - HAMMER_HALF_THICKNESS_MM)) for yh in fixture.GAPS_MM)


def stalk_table(g, numbers, m, x_mm, y_mm, z_root_mm, long_axis, length_mm, feed_speed, group,
                from_mm=0.0):
    """One [[stalk]], root end (internode 1) down at (x, y, z_root), axis +z: cases._stalk_block
    with the specimen keys replaced (whole stalk, or `cut` = [from_mm, from_mm + length_mm]
    from the root end when that is shorter than the stalk) and the feed velocity added."""
    total_mm = 1e3 * sum(g["lengths"])
    case = cases.Case("impact", 1, 1)  # impact: axes_scale 1 (the stalk as described)
    text = cases._stalk_block(case, g, numbers, length_mm * 1e-3,
                              (x_mm * 1e-3, y_mm * 1e-3, z_root_mm * 1e-3), (0, 0, 1), long_axis,
                              cases.DEFAULT, m, group)
    lines = []
    for line in text.splitlines():
        if line.startswith(("internode =", "length =")):
            continue
        if line.startswith("[[stalk]]"):
            line = (f"[[stalk]]   # {group}: whole stalk ({total_mm:.0f} mm), root end down"
                    if length_mm >= total_mm - 1e-6 else
                    f"[[stalk]]   # {group}: {from_mm:g} to {from_mm + length_mm:g} mm from the "
                    "root end, root side down")
        elif line.startswith("skin_thickness"):
            line = (f"skin_thickness = {rind_thickness_list(g)}   # per internode, root first "
                    "(INPUTS.md)")
        lines.append(line)
        if line.startswith("skin_thickness") and length_mm < total_mm - 1e-6:
            lines.append(f'cut = ["{from_mm:g} mm", "{from_mm + length_mm:g} mm"]')
    lines.append(f"velocity = [0, 0, {-feed_speed:g}]   # m/s: the feed speed ([feed] holds it)")
    return "\n".join(lines) + "\n"


def bodies_block(rpm, ramp_time, lid=True):
    """The machine's [[bodies]]; the lid comes last, so the other bodies keep their order."""
    parts = [fixture.machine_bodies(
        rpm=f"{rpm:g}", ramp_time=f"{ramp_time:g}", rpm_note="paper: 1600 rpm (GB/T 20788)",
        ramp_note="s of linear spin-up from rest (0: at speed at once)")]
    k = 0
    for yh in fixture.GAPS_MM:
        for pin, phi in enumerate(fixture.PIN_ANGLES_DEG):
            parts.append(fixture.hammer(k, pin, phi, yh))
            k += 1
    if lid:
        parts.append(fixture.lid_body())
    return "\n".join(parts)


def feed_block(feed_speed, release_z_mm, inlet_z_mm, outlet_z_mm, outflow_z_mm, stop_delay):
    text = f"""[feed]                    # feed rollers at the chamber mouth
point = [0, 0, "{release_z_mm:g} mm"]  # a point of the release plane
normal = [0, 0, 1]        # towards the held side: particles on this side move rigidly
velocity = [0, 0, {-feed_speed:g}]   # m/s, the feed speed; held particles do not interact with each other or with bodies

[outflow]                 # particles that pass this plane are retired (frozen, inert)
point = [0, 0, "{outflow_z_mm:g} mm"]
normal = [0, 0, 1]        # towards the kept side

[[planes]]                # crossing monitors: first time any particle centre is past the plane
name = "inlet"
point = [0, 0, "{inlet_z_mm:g} mm"]
normal = [0, 0, -1]       # direction of travel

[[planes]]
name = "outlet"
point = [0, 0, "{outlet_z_mm:g} mm"]
normal = [0, 0, -1]
"""
    if stop_delay is not None and stop_delay >= 0:
        text += f"""
[stop]                    # end the run this long after a plane's first crossing
plane = "outlet"
delay = {stop_delay:g}
"""
    return text


def deck_text(kind="full", feed_speed=1.0, rpm=1600.0, contact_scale=1.0, friction_scale=1.0,
              restitution_scale=1.0, dt_scale=1.0, stalks=None, stalk_length_mm=None,
              duration=None, stalk_x_mm=None, stalk_y_mm=None, root_z_mm=None, ramp_time=None,
              release_z_mm=RELEASE_Z_MM, inlet_z_mm=None, outlet_z_mm=None, outflow_z_mm=None,
              stop_delay=None, snapshot_interval=None, params_path=CALIBRATED, out_dir=HERE,
              contact_moduli="stiff-steel", lid=True):
    """Deck text of the full or the smoke crusher deck; None arguments take the kind's
    defaults (KINDS below). Mesh paths are relative to out_dir, the deck's folder. lid=False
    leaves the chute open at its top (the decks before 2026-12-15)."""
    d = dict(KINDS[kind])
    for key, val in (("stalks", stalks), ("stalk_length_mm", stalk_length_mm),
                     ("duration", duration), ("stalk_x_mm", stalk_x_mm),
                     ("stalk_y_mm", stalk_y_mm), ("root_z_mm", root_z_mm),
                     ("ramp_time", ramp_time), ("inlet_z_mm", inlet_z_mm),
                     ("outlet_z_mm", outlet_z_mm), ("outflow_z_mm", outflow_z_mm),
                     ("stop_delay", stop_delay), ("snapshot_interval", snapshot_interval)):
        if val is not None:
            d[key] = val
    p = calibrated_parameters(params_path)
    m = scaled_materials(contact_scale, friction_scale, restitution_scale, contact_moduli, p)
    steel = (steel_pair_moduli(m, cases.measured_contact_moduli(), contact_scale)
             if contact_moduli == "stiff-steel" else None)
    interactions = cases._interactions_block(m, steel)
    g = cases.stalk_geometry()
    numbers = cases.read_specimen_numbers()
    total_mm = 1e3 * sum(g["lengths"])
    length_mm = min(d["stalk_length_mm"], total_mm - d["stalk_from_mm"])
    if not cases.softening(p):
        raise ValueError(f"{params_path}: not a softening-bond set (no gf_<m> > 0)")

    grid = grid_positions(d["stalk_x_mm"], d["stalk_y_mm"])
    if d["stalks"] > len(grid):
        raise ValueError(f"{d['stalks']} stalks but only {len(grid)} grid positions")
    layout = grid[:d["stalks"]]
    long_mm, short_mm = 1e3 * max(g["long"]), 1e3 * max(g["short"])
    clearance = check_layout(layout, long_mm, short_mm)
    if d["root_z_mm"] - 2.0 <= release_z_mm:
        raise ValueError("the root end must start above the release plane (held)")

    dt_est, stiff, k_stiff, m_light = bond_dt_estimate(p, m)
    dt = DT_FRACTION_OF_ESTIMATE * dt_est * dt_scale
    stiff_name = {"lower": "lower skin", "upper": "upper skin", "pulp": "pulp"}[stiff]

    def half_width_y(la):
        return (short_mm if la[0] else long_mm) / 2

    placement = "\n".join(
        f"#   stalk{i + 1}: centre x = {x:g} mm, y = {y:g} mm, long axis along "
        f"{'x' if la[0] else 'y'}; {hammer_overlap_mm(y, half_width_y(la)):.1f} mm of its root "
        f"section's width lies in a hammer plane"
        for i, (x, y, la) in enumerate(layout))
    d["title"] = d["title"].format(n=d["stalks"], length=length_mm, v=feed_speed, rpm=rpm)
    rel = os.path.relpath(GEOMETRY, out_dir).replace(os.sep, "/")
    deck_name = f"crusher_{kind}.toml"
    out_run = f"out/crusher_{kind}"
    run_hint = (f"#   build/stalkdem run runs/crusher/{deck_name} --out {out_run}\n"
                f"#   mpirun -n 2 build/stalkdem run runs/crusher/{deck_name} --out {out_run}\n"
                f"#   bash runs/crusher/run_local.sh 2 build {out_run} runs/crusher/{deck_name}")
    args = (f"feed_speed={feed_speed:g} rpm={rpm:g} contact_scale={contact_scale:g} "
            f"friction_scale={friction_scale:g} restitution_scale={restitution_scale:g} "
            f"dt_scale={dt_scale:g} stalks={d['stalks']} stalk_length_mm={length_mm:g} "
            f"duration={d['duration']:g}")
    lid_note = ("The chute is closed at z = 320 mm by the body feed_lid (their housing): "
                "held particles\n# pass it, fragments thrown back up stop there." if lid else
                "The chute is open at its top (--open-chute): fragments thrown back up can "
                "leave the machine.")
    header = f"""# {d['title']}
# Generated by runs/crusher/make_decks.py ({args}); edit that, not this file.
# Run it from the repository root:
{run_hint}
# (runs/crusher/README.md: assumptions, the sensitivity and time-step studies, the report.)
#
# Stalk model: the calibrated softening-bond set (runs/paper/calibrated_parameters.json) with
# the friction and restitution inputs of runs/paper/INPUTS.md and the "{contact_moduli}" contact
# moduli (make_decks.scaled_materials; stiff-steel: the paper decks' moduli between stalk
# particles, the measured compression moduli [A24] against steel, which hold fragments pressed
# against the wall where the softened ones let them through); crusher geometry
# runs/geometry/README.md section 4 (every dimension assumed, the paper gives none). The feed
# (ASSUMED: the paper gives no feed speed or mechanism) holds each stalk rigidly at
# {feed_speed:g} m/s down the chute until it passes the chamber mouth (z = {release_z_mm:g} mm),
# like feed rollers; the feed-to-discharge time is planes outlet minus inlet first_time.
# {lid_note}
# Stalks, vertical, root end (internode 1) down at z = {d['root_z_mm']:g} mm (smallest
# clearance to a chute wall or another stalk {clearance:.1f} mm for a {long_mm:g} x {short_mm:g} mm
# section; hammer plates at y = {', '.join(str(y) for y in fixture.GAPS_MM)} mm, 8 mm thick):
{placement}
# Monitor planes: inlet z = {d['inlet_z_mm']:g} mm, outlet z = {d['outlet_z_mm']:g} mm (first
# crossing of any particle centre); particles below z = {d['outflow_z_mm']:g} mm are retired.
title = "{d['title']}"

[simulation]
bond_model = "softening_bond"
# dt = {dt_scale:g} x {DT_FRACTION_OF_ESTIMATE:g} x the estimate {dt_est:.4g} s of make_decks.bond_dt_estimate,
# set here by the {stiff_name} bond: kn pi rb^2 = {p[f'kn_{stiff}']:.4g} N/m^3 x pi
# ({1e3 * p[f'rb_{stiff}']:.4g} mm)^2 = {k_stiff:.4g} N/m on its lightest particle (bounded below by
# 0.3 of a 2 mm sphere of its real density, {m_light:.3g} kg) with 10 effective partners.
# stalkdem's own critical step (`stalkdem check`, bonds) is in runs/crusher/README.md (Time step);
# max_dt_fraction = 0.45 is checked at every start.
dt = {dt:.4g}
duration = {d['duration']:g}
gravity = [0, 0, -9.81]
skin = "2 mm"              # fragments reach ~50 m/s; the neighbour list is rebuilt after skin/2
local_damping = 0
max_dt_fraction = 0.45

[output]
snapshot_interval = {d['snapshot_interval']:g}
timeseries_interval = 1e-4
progress_interval = 30
checkpoint_wall_interval = {d['checkpoint_wall_interval']:g}   # s of wall time (0: none)
checkpoint_at_end = {'true' if d['checkpoint_at_end'] else 'false'}

[parallel]                 # the defaults, written out
rebalance_threshold = 1.1
rebalance_interval = 200
"""
    stalk_tables = "\n".join(
        stalk_table(g, numbers, m, x, y, d["root_z_mm"], la, length_mm, feed_speed,
                    f"stalk{i + 1}", d["stalk_from_mm"])
        for i, (x, y, la) in enumerate(layout))
    text = "\n".join([
        header, cases._materials_block(p, m), interactions, cases._bonds_block(p),
        stalk_tables,
        feed_block(feed_speed, release_z_mm, d["inlet_z_mm"], d["outlet_z_mm"],
                   d["outflow_z_mm"], d["stop_delay"]),
        bodies_block(rpm, d["ramp_time"], lid),
    ])
    return text.replace('"../geometry/', f'"{rel}/')


def bond_dt_estimate(p, m):
    """Bond-limited step estimate (s) and what sets it: (dt, material, k N/m, mass kg).

    cases.bond_dt as cases._dt uses it, but each material's bond on that material's
    lightest particle, bounded below by 0.3 of a 2 mm sphere of its real density: pulp
    particles are lighter than skin ones, and a stiff pulp bond on a pith particle can set
    the step (cases._dt bounds every mass by the rind's).
    """
    r = 2e-3
    # a skin-pulp pair's lighter particle is the pith one
    rho = {"lower": m["rho_rind"], "upper": m["rho_rind"], "pulp": m["rho_pith"],
           "lower_pulp": m["rho_pith"], "upper_pulp": m["rho_pith"]}
    best = None
    for mat in cases.MATERIAL_ROWS + tuple(cases.PAIR_ROWS):
        b = cases.bond_row(p, mat)
        mass = 0.3 * rho[mat] * 4.0 / 3.0 * math.pi * r ** 3
        dt = cases.bond_dt(b["kn"], b["rb"], mass)
        if best is None or dt < best[0]:
            best = (dt, mat, cases.bond_stiffness(b["kn"], b["rb"]), mass)
    return best


# bond_dt_estimate against stalkdem's critical step (`stalkdem check`) for the calibrated set:
# 0.50 of the estimate is about 0.4 of the critical step (README, "Time step").
DT_FRACTION_OF_ESTIMATE = 0.50

KINDS = {
    "full": dict(
        title="9RS-60 crusher: {n} x {length:g} mm stalks fed at {v:g} m/s, calibrated softening "
              "bonds, rotor {rpm:g} rpm",
        stalks=6, stalk_length_mm=1700.0, stalk_from_mm=0.0, duration=0.6,
        stalk_x_mm=(-60.0, 0.0, 60.0), stalk_y_mm=(-35.0, 35.0), root_z_mm=610.0,
        ramp_time=0.1, inlet_z_mm=600.0, outlet_z_mm=-500.0, outflow_z_mm=-510.0,
        stop_delay=0.05, snapshot_interval=0.01, checkpoint_wall_interval=600,
        checkpoint_at_end=True),
    # One 150 mm piece across node 5 (710-860 mm from the root: lower skin of internode 5, upper
    # skin of internode 6, so the upper-skin bonds set the critical step as in the full deck) in
    # the hammer plane y = 35 mm (at y = 0 it would pass between the hammers to the disc rim,
    # r = 200 mm, 0.1 s later), at x = 60 mm, the side the hammers move down on (at x = 0 the
    # first pieces are thrown back up the chute and the first discharge comes later); monitors
    # at the chamber bottom.
    "smoke": dict(
        title="9RS-60 crusher smoke test: {n} x {length:g} mm piece across node 5 fed at {v:g} m/s, rotor "
              "{rpm:g} rpm from the start",
        stalks=1, stalk_length_mm=150.0, stalk_from_mm=710.0, duration=0.15,
        stalk_x_mm=(60.0,), stalk_y_mm=(35.0,), root_z_mm=320.0,
        ramp_time=0.0, inlet_z_mm=310.0, outlet_z_mm=-300.0, outflow_z_mm=-310.0,
        stop_delay=0.002, snapshot_interval=0.005, checkpoint_wall_interval=0,
        checkpoint_at_end=False),
}


def write(kind, out_dir, **kw):
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"crusher_{kind}.toml")
    with open(path, "w") as f:
        f.write(deck_text(kind, out_dir=out_dir, **kw))
    return path


def mm_list(s):
    return tuple(float(v) for v in s.split(","))


def add_arguments(ap):
    """The variant options, shared with sensitivity.py and dt_study.py."""
    f, s = KINDS["full"], KINDS["smoke"]
    ap.add_argument("--feed-speed", type=cli_args.above(0.0), default=1.0,
                    help="m/s (default 1.0; ASSUMED, the paper gives none)")
    ap.add_argument("--rpm", type=cli_args.at_least(0.0, float), default=1600.0,
                    help="rotor speed (default 1600, paper)")
    ap.add_argument("--contact-scale", type=cli_args.above(0.0), default=1.0,
                    help="factor on the stalk materials' youngs_modulus (default 1.0)")
    ap.add_argument("--friction-scale", type=cli_args.at_least(0.0, float), default=1.0,
                    help="factor on every static friction coefficient (default 1.0)")
    ap.add_argument("--restitution-scale", type=cli_args.at_least(0.0, float), default=1.0,
                    help=f"factor on every restitution coefficient, clipped to {RESTITUTION_MAX} "
                         "(default 1.0)")
    ap.add_argument("--dt-scale", type=cli_args.above(0.0), default=1.0,
                    help="factor on dt = DT_FRACTION_OF_ESTIMATE x bond_dt_estimate (default 1.0)")
    ap.add_argument("--stalks", type=cli_args.at_least(1),
                    help=f"number of stalks (default full {f['stalks']}, smoke {s['stalks']})")
    ap.add_argument("--stalk-length-mm", type=cli_args.above(0.0),
                    help=f"stalk length from the root end (default full {f['stalk_length_mm']:g} "
                         f"= whole stalk, smoke {s['stalk_length_mm']:g})")
    ap.add_argument("--duration", type=cli_args.above(0.0),
                    help=f"s (default full {f['duration']:g}, smoke {s['duration']:g})")
    ap.add_argument("--stalk-x-mm", type=mm_list,
                    help="stalk grid columns x (mm), comma separated, written "
                         "--stalk-x-mm=-60,0,60 (default full -60,0,60; smoke 0)")
    ap.add_argument("--stalk-y-mm", type=mm_list,
                    help="stalk grid rows y (mm), comma separated, written "
                         "--stalk-y-mm=-35,35 (default full -35,35, the two inner hammer planes; smoke 35)")
    ap.add_argument("--root-z-mm", type=float,
                    help=f"root end height, mm (default full {f['root_z_mm']:g}, "
                         f"smoke {s['root_z_mm']:g})")
    ap.add_argument("--ramp-time", type=cli_args.at_least(0.0, float),
                    help=f"rotor spin-up time, s (default full {f['ramp_time']:g}, smoke 0)")
    ap.add_argument("--contact-moduli", choices=CONTACT_MODULI, default="stiff-steel",
                    help="stiff-steel (default): the paper decks' stalk moduli between stalk "
                         "particles and the measured compression moduli [A24] against steel; "
                         "measured: those everywhere; calibration: the paper decks' everywhere")
    ap.add_argument("--stop-delay", type=float,
                    help="[stop] delay after the outlet's first crossing, s; < 0: no [stop] "
                         f"(default full {f['stop_delay']:g}, smoke {s['stop_delay']:g})")
    ap.add_argument("--open-chute", action="store_true",
                    help="leave out the feed_lid body that closes the chute at z = 320 mm "
                         "(the decks before 2026-12-15)")


def kwargs_from(a):
    return dict(feed_speed=a.feed_speed, rpm=a.rpm, contact_scale=a.contact_scale,
                friction_scale=a.friction_scale, restitution_scale=a.restitution_scale,
                dt_scale=a.dt_scale, stalks=a.stalks, stalk_length_mm=a.stalk_length_mm,
                duration=a.duration, stalk_x_mm=a.stalk_x_mm, stalk_y_mm=a.stalk_y_mm,
                root_z_mm=a.root_z_mm, ramp_time=a.ramp_time, stop_delay=a.stop_delay,
                contact_moduli=a.contact_moduli, lid=not a.open_chute)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=HERE, help="folder for the decks (default runs/crusher)")
    ap.add_argument("--which", choices=("full", "smoke", "both"), default="both",
                    help="which deck(s) to write (default both)")
    add_arguments(ap)
    a = ap.parse_args()
    kw = kwargs_from(a)
    for kind in ("full", "smoke") if a.which == "both" else (a.which,):
        print(write(kind, a.out, **kw))


if __name__ == "__main__":
    main()
