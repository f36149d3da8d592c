#!/usr/bin/python3
"""Tests of postproc/crusher_report.py on synthetic run folders written here.

Each test writes summary.json, timeseries.csv, snapshots.h5 (and where needed checkpoint.h5 and
bodies.h5) in the layout of postproc/FORMAT.md plus the lead's additions (per-snapshot 'mass',
monitor planes, outflow and feed entries), then compares the module's numbers with values
worked out by hand in the comments: chain lengths (n - 1) x spacing + diameter, mass fractions
passing, a linearly growing drive energy (power = its slope), and the paper's 1.14 s / 1.04 s.
"""

import contextlib
import csv
import io
import json
import math
import os
import sys
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "postproc"))

import crusher_report as cr  # noqa: E402

BODY_COLUMNS = ["fx", "fy", "fz", "tx", "ty", "tz", "torque_axis", "dx", "dy", "dz", "angle",
                "omega", "kinetic", "potential", "work_on_particles"]

# Rotor speed of the synthetic run: -1600 rpm about +y (negative on purpose: the torque is
# power / |omega|), reached linearly over a 0.1 s ramp.
OMEGA = -1600.0 * 2.0 * math.pi / 60.0
RAMP = 0.1


def particles():
    """Two bonded chains and three loose particles; rows sorted by id (as the writer does).

    Chain A: 5 particles, radius 2 mm, spacing 4 mm along x at z = 0.1 m, 1 g each:
      length = 4 x 4 + 2 x 2 = 20 mm, mass 5 g, material 0.
    Chain B: 10 particles, radius 2 mm, spacing 4 mm along (1, 1, 1)/sqrt(3), centred at
      z = -0.6 m (below the -0.5 m outlet plane: discharged), 2 g each: length 9 x 4 + 4 =
      40 mm, mass 20 g; the first 4 are material 1, the other 6 material 2 (40 / 60 % by mass).
    Singles: radius 1.5 mm (length 3 mm), 1 g each, at z = 0, 0.05 and -0.7 m (the last one
      discharged). Total 28 g.
    Ids start at 101 and step by 3 (not row numbers), so matching by gid is exercised.
    """
    pos, rad, mass, mat = [], [], [], []
    for k in range(5):
        pos.append([0.004 * k, 0.0, 0.1])
        rad.append(0.002), mass.append(1e-3), mat.append(0)
    d = np.ones(3) / math.sqrt(3.0)
    for k in range(10):
        pos.append(list(np.array([0.0, 0.0, -0.6]) + (k - 4.5) * 0.004 * d))
        rad.append(0.002), mass.append(2e-3), mat.append(1 if k < 4 else 2)
    for z in (0.0, 0.05, -0.7):
        pos.append([0.05, 0.0, z])
        rad.append(0.0015), mass.append(1e-3), mat.append(0)
    bonds = [[k, k + 1] for k in range(4)] + [[5 + k, 6 + k] for k in range(9)]
    ids = 101 + 3 * np.arange(len(pos), dtype=np.uint64)
    return {"id": ids, "position": np.array(pos), "radius": np.array(rad),
            "mass": np.array(mass), "material": np.array(mat, dtype=np.int32),
            "bonds": np.array(bonds, dtype=np.int64)}


def write_snapshots(path, steps_times, p, with_mass=True, extra_broken_bond=False):
    with h5py.File(path, "w") as f:
        for step, time in steps_times:
            g = f.create_group(f"step_{step:010d}")
            g.attrs["step"] = step
            g.attrs["time"] = time
            n = len(p["id"])
            g["id"] = p["id"]
            g["material"] = p["material"]
            g["radius"] = p["radius"]
            g["position"] = p["position"]
            g["velocity"] = np.zeros((n, 3))
            g["angular_velocity"] = np.zeros((n, 3))
            g["force"] = np.zeros((n, 3))
            g["vertex_index"] = np.arange(n, dtype=np.int64)
            bonds = p["bonds"]
            if extra_broken_bond:
                # A broken bond joining the two chains, marked by a bond_state of 1 (tensile).
                bonds = np.vstack([bonds, [[4, 5]]])
                g["bond_state"] = np.array([0] * len(p["bonds"]) + [1], dtype=np.int32)
            g["bond_connectivity"] = bonds
            g["bond_ids"] = p["id"][bonds]
            if with_mass:
                g["mass"] = p["mass"]


def write_csv(path, columns):
    names = list(columns)
    n = len(columns[names[0]])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for i in range(n):
            w.writerow([repr(float(columns[c][i])) for c in names])


def drive_timeseries(discharge=True):
    """t = k / 200 s, k = 0..300 (0 .. 1.5 s), exact in k.

    Energy rates (W): rotor work 100, hammer00 work 30 and kinetic 20 (on top of 5 J), hammer01
    nothing, potentials constant (-3 J): drive power 150 W at every time. The chamber's work
    grows at 1e6 W: a fixed body, it must not count. Retired mass 0 up to k = 240 (1.2 s), then
    linear to 21 g at k = 280 (1.4 s), constant after (all zero when discharge is False).
    """
    k = np.arange(301)
    t = k / 200.0
    omega = OMEGA * np.minimum(t / RAMP, 1.0)
    angle = np.where(t < RAMP, OMEGA * t * t / (2 * RAMP), OMEGA * (t - RAMP / 2))
    cols = {"time": t, "step": k * 1000.0, "bonds_intact": np.full(t.size, 13.0),
            "bonds_broken": np.zeros(t.size)}
    bodies = {
        "chamber": {"work_on_particles": 1e6 * t},
        "rotor": {"work_on_particles": 100.0 * t, "omega": omega, "angle": angle,
                  "kinetic": 0.5 * 0.98 * omega ** 2},
        "hammer00": {"work_on_particles": 30.0 * t, "kinetic": 5.0 + 20.0 * t,
                     "potential": np.full(t.size, -3.0), "omega": omega, "angle": angle},
        "hammer01": {"potential": np.full(t.size, -3.0), "omega": omega, "angle": angle},
    }
    for name, vals in bodies.items():
        for c in BODY_COLUMNS:
            cols[f"{name}_{c}"] = vals.get(c, np.zeros(t.size))
    retired = 0.021 * np.clip((k - 240) / 40.0, 0.0, 1.0) if discharge else np.zeros(t.size)
    cols["retired_mass"] = retired
    cols["retired_particles"] = np.where(retired > 0, 11.0, 0.0)
    cols["held_mass"] = np.full(t.size, 0.008)
    cols["held_particles"] = np.full(t.size, 4.0)
    return cols


def write_run(run, discharge=True, summary_planes=True, with_mass=True, bodies=True):
    """A run folder: summary.json, timeseries.csv, snapshots.h5 (steps 0, 150000, 300000)."""
    os.makedirs(run, exist_ok=True)
    summary = {"stalkdem_version": "test", "deck": "crusher.toml", "ranks": 2, "particles": 18,
               "steps": 300000, "time": 1.5, "dt": 5e-6, "wall_seconds": 120.0,
               "particle_steps_per_second": 45000.0, "bonds_intact": 13, "bonds_broken": 0,
               "stopped_early": False,
               "feed": {"held_particles": 4, "held_mass": 0.008}}
    if summary_planes:
        summary["planes"] = {
            "inlet": {"first_time": 0.1, "particles_past": 18, "mass_past": 0.028},
            "outlet": {"first_time": 1.2 if discharge else None,
                       "particles_past": 11 if discharge else 0,
                       "mass_past": 0.021 if discharge else 0.0}}
        summary["outflow"] = {"retired_particles": 11 if discharge else 0,
                              "retired_mass": 0.021 if discharge else 0.0,
                              "first_time": 1.21 if discharge else None}
    with open(os.path.join(run, "summary.json"), "w") as f:
        json.dump(summary, f)
    write_csv(os.path.join(run, "timeseries.csv"), drive_timeseries(discharge))
    p = particles()
    write_snapshots(os.path.join(run, "snapshots.h5"), [(0, 0.0), (150000, 0.75), (300000, 1.5)],
                    p, with_mass=with_mass)
    if bodies:
        with h5py.File(os.path.join(run, "bodies.h5"), "w") as f:
            f["mesh/rotor/faces"] = np.array([[0, 1, 2]], dtype=np.int64)
            f["mesh/rotor/reference_vertices"] = np.array([[0.1, 0, 0], [0, 0, 0.1], [0, 0.1, 0]])
            f["mesh/rotor"].attrs["name"] = "rotor"
            for step, time in [(0, 0.0), (150000, 0.75), (300000, 1.5)]:
                g = f.create_group(f"step_{step:010d}")
                g.attrs["step"], g.attrs["time"] = step, time
                g["rotor/vertices"] = np.array([[0.1, 0, 0], [0, 0, 0.1], [0, 0.1, 0]])
    return p


class RunTestCase(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.run = os.path.join(self.tmp.name, "run")

    def tearDown(self):
        self.tmp.cleanup()


class FeedToDischargeTest(RunTestCase):
    def test_from_summary_planes(self):
        write_run(self.run)
        r = cr.feed_to_discharge(self.run)
        self.assertEqual(r["inlet_time"], 0.1)
        self.assertEqual(r["outlet_time"], 1.2)
        self.assertAlmostEqual(r["feed_to_discharge"], 1.1, places=12)
        self.assertEqual((r["measured"], r["paper_simulated"]), (1.14, 1.04))
        # (1.1 - 1.14) / 1.14 = -3.5088 %; (1.1 - 1.04) / 1.04 = +5.7692 %;
        # the paper's own (1.04 - 1.14) / 1.14 = -8.7719 % (printed 8.77 %).
        self.assertAlmostEqual(r["diff_vs_measured_percent"], -0.04 / 1.14 * 100, places=9)
        self.assertAlmostEqual(r["diff_vs_paper_percent"], 0.06 / 1.04 * 100, places=9)
        self.assertAlmostEqual(abs(r["paper_vs_measured_percent"]), 8.77, delta=0.005)

    def test_from_timeseries_columns_when_summary_has_no_planes(self):
        write_run(self.run, summary_planes=False)
        path = os.path.join(self.run, "timeseries.csv")
        cols = drive_timeseries()
        t = cols["time"]
        cols["inlet_particles_past"] = np.where(t >= 0.25, 3.0, 0.0)  # first at k = 50: 0.25 s
        cols["outlet_particles_past"] = np.where(t >= 1.3, 1.0, 0.0)  # first at k = 260: 1.3 s
        write_csv(path, cols)
        r = cr.feed_to_discharge(self.run)
        self.assertAlmostEqual(r["inlet_time"], 0.25, places=12)
        self.assertAlmostEqual(r["outlet_time"], 1.3, places=12)
        self.assertAlmostEqual(r["feed_to_discharge"], 1.05, places=12)

    def test_missing_plane_is_a_clear_error(self):
        write_run(self.run, summary_planes=False)
        with self.assertRaisesRegex(KeyError, "planes.inlet.first_time.*inlet_particles_past"):
            cr.feed_to_discharge(self.run)


class FragmentTest(RunTestCase):
    def check_fragments(self, fr):
        lst = fr["fragments"]
        self.assertEqual(len(lst), 5)  # 2 chains + 3 singles
        self.assertEqual([f["particles"] for f in lst], [10, 5, 1, 1, 1])
        b, a = lst[0], lst[1]
        self.assertAlmostEqual(b["mass"], 0.020, places=12)
        self.assertAlmostEqual(a["mass"], 0.005, places=12)
        self.assertAlmostEqual(b["length"], 9 * 0.004 + 0.004, places=12)  # 40 mm
        self.assertAlmostEqual(a["length"], 4 * 0.004 + 0.004, places=12)  # 20 mm
        for f in lst[2:]:
            self.assertAlmostEqual(f["length"], 0.003, places=12)
        np.testing.assert_allclose(b["centroid"], [0.0, 0.0, -0.6], atol=1e-12)
        np.testing.assert_allclose(a["centroid"], [0.008, 0.0, 0.1], atol=1e-12)
        # Equal-mass singles keep row order: z = 0, 0.05, -0.7 (the last one discharged).
        self.assertEqual([f["discharged"] for f in lst], [True, False, False, False, True])
        self.assertAlmostEqual(b["materials"]["material_1"], 0.4, places=12)
        self.assertAlmostEqual(b["materials"]["material_2"], 0.6, places=12)
        self.assertAlmostEqual(fr["total_mass"], 0.028, places=12)

    def test_chains_and_singles(self):
        write_run(self.run)
        fr = cr.fragments(self.run)
        self.assertEqual(fr["step"], 300000)
        self.assertEqual(fr["bonds"], 13)
        self.assertEqual(fr["outlet_z"], -0.5)
        self.check_fragments(fr)
        # Discharged singles: the single at z = -0.7 is the only discharged one.
        discharged = sorted(round(f["centroid"][2], 6) for f in fr["fragments"] if f["discharged"])
        self.assertEqual(discharged, [-0.7, -0.6])

    def test_broken_bond_rows_are_dropped(self):
        write_run(self.run)
        write_snapshots(os.path.join(self.run, "snapshots.h5"), [(7, 0.1)], particles(),
                        extra_broken_bond=True)
        fr = cr.fragments(self.run)
        self.assertEqual(len(fr["fragments"]), 5)  # the chains stay apart
        self.assertEqual(fr["bonds"], 13)

    def test_outlet_plane_from_summary(self):
        write_run(self.run)
        with open(os.path.join(self.run, "summary.json")) as f:
            s = json.load(f)
        s["planes"]["outlet"]["z"] = -0.65  # only the single at -0.7 is below it
        with open(os.path.join(self.run, "summary.json"), "w") as f:
            json.dump(s, f)
        fr = cr.fragments(self.run)
        self.assertEqual(fr["outlet_z"], -0.65)
        self.assertEqual(sum(f["discharged"] for f in fr["fragments"]), 1)

    def test_outlet_plane_and_material_names_from_the_deck(self):
        write_run(self.run)
        with open(os.path.join(self.run, "crusher.toml"), "w") as f:  # summary's "deck"
            f.write('[[materials]]\nname = "lower_skin"\n[[materials]]\nname = "upper_skin"\n'
                    '[[materials]]\nname = "inner_pulp"\n'
                    '[[planes]]\nname = "outlet"\npoint = [0, 0, "-650 mm"]\n'
                    'normal = [0, 0, -1]\n')
        fr = cr.fragments(self.run)
        self.assertAlmostEqual(fr["outlet_z"], -0.65, places=15)
        self.assertEqual(sum(f["discharged"] for f in fr["fragments"]), 1)  # the single at -0.7
        self.assertAlmostEqual(fr["fragments"][0]["materials"]["upper_skin"], 0.4, places=12)
        self.assertAlmostEqual(fr["fragments"][1]["materials"]["lower_skin"], 1.0, places=12)

    def test_deck_lengths(self):
        self.assertEqual(cr.deck_length("600 mm"), 0.6)
        self.assertEqual(cr.deck_length("-51 cm"), -0.51)
        self.assertEqual(cr.deck_length("2 m"), 2.0)
        self.assertEqual(cr.deck_length(0.25), 0.25)
        self.assertIsNone(cr.deck_length("2 ft"))

    def test_masses_from_checkpoint_by_gid(self):
        p = write_run(self.run, with_mass=False)
        order = np.random.default_rng(3).permutation(len(p["id"]))
        with h5py.File(os.path.join(self.run, "checkpoint.h5"), "w") as f:
            f["particles/gid"] = p["id"][order]
            f["particles/mass"] = p["mass"][order]
        fr = cr.fragments(self.run)
        self.check_fragments(fr)
        self.assertIn("checkpoint.h5", fr["mass_source"])

    def test_no_masses_is_a_clear_error(self):
        write_run(self.run, with_mass=False)
        with self.assertRaisesRegex(KeyError, "no 'mass' dataset.*checkpoint.h5"):
            cr.fragments(self.run)


class SizeDistributionTest(RunTestCase):
    def test_mass_fractions_passing_and_d_values(self):
        write_run(self.run)
        sd = cr.size_distribution(cr.fragments(self.run), [5, 10, 20, 50])
        a = sd["all"]
        # Lengths 3 mm (3 g), 20 mm (5 g), 40 mm (20 g) of 28 g.
        np.testing.assert_allclose(a["passing"], [3 / 28, 3 / 28, 8 / 28, 1.0], rtol=1e-12)
        self.assertEqual(a["fragments"], 5)
        self.assertEqual(a["particles"], 18)
        # Curve (3, 3/28), (20, 8/28), (40, 1): d10 below the first point -> 3 mm;
        # d50 = 20 + (14 - 8) / 20 x 20 = 26 mm; d90 = 20 + (25.2 - 8) / 20 x 20 = 37.2 mm.
        self.assertAlmostEqual(a["d10_mm"], 3.0, places=9)
        self.assertAlmostEqual(a["d50_mm"], 26.0, places=9)
        self.assertAlmostEqual(a["d90_mm"], 37.2, places=9)
        d = sd["discharged"]
        # Discharged: 3 mm (1 g) and 40 mm (20 g): passing 1/21 up to 20 mm;
        # d50 = 3 + (10.5 - 1) / 20 x 37 = 20.575 mm.
        np.testing.assert_allclose(d["passing"], [1 / 21, 1 / 21, 1 / 21, 1.0], rtol=1e-12)
        self.assertAlmostEqual(d["d50_mm"], 20.575, places=9)
        self.assertAlmostEqual(d["mass"], 0.021, places=12)

    def test_nothing_discharged(self):
        frags = [{"length": 0.01, "mass": 1.0, "particles": 2, "discharged": False}]
        sd = cr.size_distribution(frags, [5, 20])
        self.assertEqual(sd["all"]["passing"], [0.0, 1.0])
        self.assertEqual(sd["discharged"]["passing"], [None, None])
        self.assertIsNone(sd["discharged"]["d50_mm"])


class DriveTest(RunTestCase):
    def test_windowed_rate_of_a_parabola(self):
        # e = t^2: (e(t + w/2) - e(t - w/2)) / w = 2 t exactly away from the ends.
        t = np.linspace(0.0, 1.0, 1001)
        rate = cr.windowed_rate(t, t * t, 0.1)
        inner = (t >= 0.05) & (t <= 0.95)
        np.testing.assert_allclose(rate[inner], 2 * t[inner], rtol=0, atol=1e-9)
        # At t = 0 the window is [0, 0.05]: rate = 0.05^2 / 0.05 = 0.05.
        self.assertAlmostEqual(rate[0], 0.05, places=9)

    def test_linear_work_gives_constant_power_and_torque(self):
        write_run(self.run)
        # by default the power is the work on the particles: 100 + 30 W
        np.testing.assert_allclose(cr.rotor_drive(self.run)["power"], 130.0, rtol=1e-9)
        d = cr.rotor_drive(self.run, include_hammer_energy=True)
        self.assertEqual(d["hammers"], ["hammer00", "hammer01"])
        np.testing.assert_allclose(d["power"], 150.0, rtol=1e-9)  # 100 + 30 + 20 W
        omega = OMEGA * np.minimum(d["time"] / RAMP, 1.0)
        ok = np.abs(omega) > 0.01 * abs(OMEGA)
        np.testing.assert_allclose(d["torque"][ok], 150.0 / np.abs(omega[ok]), rtol=1e-9)
        self.assertTrue(np.isnan(d["torque"][0]))  # omega = 0 at t = 0
        self.assertGreater(d["torque"][-1], 0.0)  # drive torque along the rotation
        # Crushing period from the inlet time 0.1 s to 1.5 s: 150 W x 1.4 s = 210 J; after the
        # ramp the rotor turns |omega| x 1.4 rad, so the mean torque is 150 / |omega|.
        self.assertEqual(d["period"], [0.1, 1.5])
        self.assertAlmostEqual(d["drive_energy"], 210.0, places=6)
        self.assertAlmostEqual(d["mean_power"], 150.0, places=6)
        self.assertAlmostEqual(d["mean_torque"], 150.0 / abs(OMEGA), places=6)
        self.assertAlmostEqual(d["total_drive_energy"], 225.0, places=6)  # 150 W x 1.5 s
        self.assertAlmostEqual(d["work_on_particles"], 130.0 * 1.5, places=6)

    def test_specific_energy(self):
        write_run(self.run)
        d = cr.rotor_drive(self.run, include_hammer_energy=True)
        m = cr.stalk_masses(self.run)
        self.assertAlmostEqual(m["total"], 0.028, places=12)
        self.assertAlmostEqual(m["held"], 0.008, places=12)
        self.assertAlmostEqual(m["fed"], 0.020, places=12)
        self.assertAlmostEqual(m["discharged"], 0.021, places=12)
        s = cr.specific_energy(d, m)
        self.assertAlmostEqual(s["per_kg_fed"], 210.0 / 0.020, places=3)  # 10500 J/kg
        self.assertAlmostEqual(s["per_kg_discharged"], 210.0 / 0.021, places=3)  # 10000 J/kg

    def test_held_mass_from_motion_bits(self):
        p = write_run(self.run)
        with open(os.path.join(self.run, "summary.json")) as f:
            s = json.load(f)
        del s["feed"]
        with open(os.path.join(self.run, "summary.json"), "w") as f:
            json.dump(s, f)
        cols = {k: v for k, v in drive_timeseries().items() if not k.startswith("held_")}
        write_csv(os.path.join(self.run, "timeseries.csv"), cols)
        with h5py.File(os.path.join(self.run, "snapshots.h5"), "a") as f:
            motion = np.zeros(len(p["id"]), dtype=np.uint8)
            motion[[0, 1, 15]] = 4  # held: two chain-A particles and one single, 3 g
            motion[16] = 8  # retired only: not held
            f["step_0000300000/motion"] = motion
        m = cr.stalk_masses(self.run)
        self.assertAlmostEqual(m["held"], 0.003, places=12)
        self.assertAlmostEqual(m["fed"], 0.025, places=12)
        self.assertIn("motion", m["held_source"])

    def test_missing_rotor_column_is_a_clear_error(self):
        write_run(self.run)
        cols = {k: v for k, v in drive_timeseries().items() if not k.startswith("rotor_")}
        write_csv(os.path.join(self.run, "timeseries.csv"), cols)
        with self.assertRaisesRegex(KeyError,
                                    "timeseries.csv: no column 'rotor_work_on_particles'"):
            cr.rotor_drive(self.run)


class ThroughputTest(RunTestCase):
    def test_linear_discharge(self):
        write_run(self.run)
        th = cr.throughput(self.run)
        self.assertEqual(th["column"], "retired_mass")
        # 21 g from 1.2 s to 1.4 s: 0.105 kg/s = 0.378 t/h; the 10-90 % rate is the same.
        self.assertAlmostEqual(th["first_time"], 1.2, places=12)
        self.assertAlmostEqual(th["end_time"], 1.4, places=12)
        self.assertAlmostEqual(th["mean_rate_kg_s"], 0.105, places=9)
        self.assertAlmostEqual(th["mean_rate_t_h"], 0.378, places=9)
        self.assertAlmostEqual(th["rate_10_90_kg_s"], 0.105, places=9)
        self.assertFalse(th["still_discharging"])


class FrameBodiesTest(unittest.TestCase):
    def test_horizontal_plates_are_drawn_as_lines(self):
        # A lid 200 mm wide at z = 320 mm (4 vertices, flat in z) becomes one line from
        # x = -0.1 to 0.1 m; a tilted triangle (z span 0.1 m) stays points only.
        lid = np.array([[-0.1, -0.15, 0.32], [0.1, 0.15, 0.32], [0.1, -0.15, 0.32],
                        [-0.1, 0.15, 0.32]])
        tilted = np.array([[0.1, 0, 0], [0, 0, 0.1], [0, 0.1, 0]])
        fig, ax = cr.plt.subplots()
        cr._draw_bodies(ax, {"feed_lid": lid, "rotor": tilted})
        lines = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
        self.assertEqual(len(lines), 1)
        np.testing.assert_allclose(lines[0].get_xdata(), [-0.1, 0.1])
        np.testing.assert_allclose(lines[0].get_ydata(), [0.32, 0.32])
        self.assertEqual([t.get_text() for t in ax.texts], [" feed_lid"])
        points = [ln for ln in ax.lines if ln.get_marker() == ","]
        self.assertEqual(len(points[0].get_xdata()), 7)
        cr.plt.close(fig)


class ReportTest(RunTestCase):
    def test_full_report(self):
        write_run(self.run)
        out = os.path.join(self.tmp.name, "report")
        with contextlib.redirect_stdout(io.StringIO()):
            rc = cr.main([self.run, "--out", out, "--frames", "0.7,1.5",
                          "--lengths-mm", "5,10,20,50"])
        self.assertEqual(rc, 0)
        with open(os.path.join(out, "report.md")) as f:
            text = f.read()
        with open(os.path.join(out, "crusher_summary.json")) as f:
            js = json.load(f)
        self.assertTrue(js["discharged"])
        self.assertEqual(js["missing_inputs"], [])
        self.assertAlmostEqual(js["feed_to_discharge"]["feed_to_discharge"], 1.1, places=12)
        # the report leaves the hammers' kinetic energy out: 100 + 30 W of work on particles
        self.assertAlmostEqual(js["drive"]["mean_power"], 130.0, places=6)
        self.assertAlmostEqual(js["specific_energy"]["per_kg_fed"], 130 * 1.4 / 0.020, places=3)
        self.assertAlmostEqual(js["throughput"]["mean_rate_kg_s"], 0.105, places=9)
        self.assertAlmostEqual(js["size_distribution"]["all"]["d50_mm"], 26.0, places=9)
        self.assertEqual(js["fragments"]["count"], 5)
        for value in ("| stalkdem | 1.1 |", "1.14", "1.04", "| -8.77 |", "| -3.51 |", "0.105",
                      "| 26 |", "| 45000 |"):
            self.assertIn(value, text)
        self.assertNotIn("not discharged", text)
        expected = {"drive_torque_power.png", "discharged_mass.png", "size_distribution.png",
                    "frame_0000150000.png", "frame_0000300000.png"}
        self.assertEqual(set(js["plots"]), expected)
        for name in expected:
            self.assertIn(f"]({name})", text)
            with open(os.path.join(out, name), "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertNotIn(self.tmp.name, text)  # no absolute paths in the report

    def test_partial_run_says_so(self):
        write_run(self.run, discharge=False, bodies=False)
        out = os.path.join(self.tmp.name, "report")
        res = cr.write_report(self.run, out)
        with open(os.path.join(out, "report.md")) as f:
            text = f.read()
        self.assertIn("Partial run: not discharged yet", text)
        self.assertIn("Nothing discharged yet", text)
        with open(os.path.join(out, "crusher_summary.json")) as f:
            js = json.load(f)
        self.assertFalse(js["discharged"])
        self.assertIsNone(js["feed_to_discharge"]["feed_to_discharge"])
        self.assertIsNone(js["feed_to_discharge"]["diff_vs_measured_percent"])
        self.assertIsNone(js["throughput"]["mean_rate_kg_s"])
        self.assertIsNone(js["specific_energy"]["per_kg_discharged"])
        self.assertAlmostEqual(js["specific_energy"]["per_kg_fed"], 130 * 1.4 / 0.020, places=3)
        self.assertEqual(len([p for p in res["plots"] if p.startswith("frame_")]), 3)

    def test_missing_columns_are_listed_not_fatal(self):
        write_run(self.run)
        cols = {k: v for k, v in drive_timeseries().items()
                if not k.startswith("rotor_") and k != "retired_mass"}
        write_csv(os.path.join(self.run, "timeseries.csv"), cols)
        out = os.path.join(self.tmp.name, "report")
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            res = cr.write_report(self.run, out)
        self.assertIn("rotor_work_on_particles", err.getvalue())  # also told on stderr
        joined = "\n".join(res["missing_inputs"])
        self.assertIn("rotor_work_on_particles", joined)
        self.assertIn("retired_mass", joined)
        with open(os.path.join(out, "report.md")) as f:
            self.assertIn("## Missing inputs", f.read())

    def test_missing_summary_fails(self):
        os.makedirs(self.run)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = cr.main([self.run, "--out", os.path.join(self.tmp.name, "r")])
        self.assertEqual(rc, 1)
        self.assertIn("summary.json: file not found", err.getvalue())


if __name__ == "__main__":
    unittest.main()
