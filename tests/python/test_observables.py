#!/usr/bin/python3
"""Tests of postproc/observables.py against hand-computed values.

Every expected number is worked out in the test from the analytic curve or the hand-written
file, not by calling the code under test. Run: /usr/bin/python3 -m unittest (with
PYTHONPATH=postproc) or as a script.
"""

import math
import os
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "postproc"))

import observables as obs  # noqa: E402


def piecewise_curve(n=601, seat=0.0):
    """Seating (zero force up to ``seat``), a linear rise of 2e5 N/m to 200 N, a linear drop
    to 50 N over the next millimetre, then flat to 3 mm of displacement past the seat."""
    d = np.linspace(0.0, 3e-3 + seat, n)
    k = 2.0e5
    f = np.where(d <= seat, 0.0, k * (d - seat))
    d_pk = seat + 1e-3
    f = np.where(d > d_pk, 200.0 - 150.0 * (d - d_pk) / 1e-3, f)
    f = np.where(d > d_pk + 1e-3, 50.0, f)
    return d, f


class ReadTimeseriesTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def write(self, text, name="timeseries.csv"):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def test_columns_by_name_from_file_and_folder(self):
        path = self.write("time,step,press_fz\n0,0,0\n1e-4,100,-2.5\n2e-4,200,-5\n")
        for source in (path, self.dir):
            cols = obs.read_timeseries(source)
            self.assertEqual(list(cols), ["time", "step", "press_fz"])
            np.testing.assert_array_equal(cols["time"], [0.0, 1e-4, 2e-4])
            np.testing.assert_array_equal(cols["press_fz"], [0.0, -2.5, -5.0])

    def test_header_only_gives_empty_columns(self):
        cols = obs.read_timeseries(self.write("time,step\n"))
        self.assertEqual(cols["time"].size, 0)

    def test_bad_files_raise(self):
        with self.assertRaisesRegex(ValueError, "not 'time'"):
            obs.read_timeseries(self.write("step,time\n0,0\n"))
        with self.assertRaisesRegex(ValueError, "fields"):
            obs.read_timeseries(self.write("time,step\n0,0\n1\n"))
        with self.assertRaisesRegex(ValueError, "empty"):
            obs.read_timeseries(self.write(""))
        with self.assertRaisesRegex(ValueError, "not a number"):
            obs.read_timeseries(self.write("time,step\n0,abc\n"))


class CurveFeaturesTest(unittest.TestCase):
    def test_piecewise_linear_curve(self):
        d, f = piecewise_curve()
        out = obs.curve_features(d, f)
        # Peak 200 N at 1 mm; slope 2e5 N/m; drop to 50 N: (200 - 50) / 200 = 0.75;
        # energy to peak = triangle 0.5 * 200 N * 1 mm = 0.1 J. Tolerances: sampling only.
        self.assertAlmostEqual(out["peak_force"], 200.0, delta=1e-9)
        self.assertAlmostEqual(out["displacement_at_peak"], 1e-3, delta=1e-12)
        self.assertAlmostEqual(out["initial_stiffness"], 2.0e5, delta=1e-6 * 2e5)
        self.assertGreater(out["stiffness_points"], 10)
        self.assertAlmostEqual(out["post_peak_drop"], 0.75, delta=1e-9)
        self.assertAlmostEqual(out["energy_to_peak"], 0.1, delta=1e-9)
        self.assertEqual(out["n_points"], 601)

    def test_seating_is_excluded_from_stiffness_but_not_energy(self):
        d, f = piecewise_curve(n=701, seat=0.5e-3)
        out = obs.curve_features(d, f)
        self.assertAlmostEqual(out["initial_stiffness"], 2.0e5, delta=1e-6 * 2e5)
        self.assertAlmostEqual(out["displacement_at_peak"], 1.5e-3, delta=1e-12)
        self.assertAlmostEqual(out["energy_to_peak"], 0.1, delta=1e-9)

    def test_drop_window_limits_the_post_peak_search(self):
        d, f = piecewise_curve()
        out = obs.curve_features(d, f, drop_window=0.5e-3)
        # 0.5 mm past the peak the force is 200 - 150 * 0.5 = 125 N: drop 75 / 200.
        self.assertAlmostEqual(out["post_peak_drop"], 0.375, delta=1e-9)
        self.assertAlmostEqual(out["force_min_after_peak"], 125.0, delta=1e-9)

    def test_custom_stiffness_window_sees_the_second_slope(self):
        # Bilinear rise: 1e5 N/m to 50 N (0.5 mm), then 3e5 N/m to 200 N (1 mm).
        d = np.linspace(0.0, 1e-3, 1001)
        f = np.where(d <= 0.5e-3, 1e5 * d, 50.0 + 3e5 * (d - 0.5e-3))
        low = obs.curve_features(d, f, stiffness_window=(0.05, 0.2))
        high = obs.curve_features(d, f, stiffness_window=(0.3, 0.9))
        self.assertAlmostEqual(low["initial_stiffness"], 1e5, delta=1e-6 * 1e5)
        self.assertAlmostEqual(high["initial_stiffness"], 3e5, delta=1e-6 * 3e5)

    def test_noise(self):
        d, f = piecewise_curve(n=3001)
        rng = np.random.default_rng(7)
        noisy = f + rng.normal(0.0, 1.0, f.size)  # 1 N noise on a 200 N peak
        out = obs.curve_features(d, noisy)
        self.assertLess(abs(out["peak_force"] - 200.0), 6.0)  # raw maximum: noise included
        self.assertLess(abs(out["initial_stiffness"] / 2e5 - 1.0), 0.02)
        self.assertLess(abs(out["energy_to_peak"] - 0.1), 0.005)

    def test_no_post_peak_part(self):
        d = np.linspace(0.0, 1e-3, 11)
        out = obs.curve_features(d, 1e5 * d)
        self.assertEqual(out["post_peak_drop"], 0.0)
        self.assertAlmostEqual(out["peak_force"], 100.0, delta=1e-9)
        self.assertAlmostEqual(out["energy_to_peak"], 0.5 * 100.0 * 1e-3, delta=1e-12)

    def test_coarse_curve_uses_the_secant(self):
        # Only 3 samples: none lies within 10-40 % of the 200 N peak, so the crossings at
        # 20 N (0.2 mm) and 80 N (0.8 mm) give 60 N / 0.6 mm = 1e5 N/m.
        out = obs.curve_features([0.0, 1e-3, 2e-3], [0.0, 100.0, 200.0])
        self.assertEqual(out["stiffness_points"], 0)
        self.assertAlmostEqual(out["initial_stiffness"], 1e5, delta=1e-6)

    def test_bad_input_raises(self):
        with self.assertRaisesRegex(ValueError, "at least 2"):
            obs.curve_features([], [])
        with self.assertRaisesRegex(ValueError, "index 2"):
            obs.curve_features([0, 1, 2, 3], [0, 1, math.nan, 3])
        with self.assertRaisesRegex(ValueError, "displacement"):
            obs.curve_features([0, math.inf, 2], [0, 1, 2])
        with self.assertRaisesRegex(ValueError, "never positive"):
            obs.curve_features([0, 1, 2], [0, -1, -2])
        with self.assertRaisesRegex(ValueError, "points"):
            obs.curve_features([0, 1, 2], [0, 1])
        with self.assertRaisesRegex(ValueError, "stiffness_window"):
            obs.curve_features([0, 1, 2], [0, 1, 2], stiffness_window=(0.5, 0.2))


class ImpactEnergyTest(unittest.TestCase):
    def setUp(self):
        # Hammer energy 10 J until the contact at 0.5 s, down linearly to 7 J at 0.55 s, then
        # 7 J with a 0.2 J oscillation of period 10 ms (zero mean over whole periods).
        self.t = np.round(np.arange(0.0, 1.0 + 1e-9, 1e-3), 12)
        e = np.full(self.t.size, 10.0)
        ramp = (self.t > 0.5) & (self.t <= 0.55)
        e[ramp] = 10.0 - 3.0 * (self.t[ramp] - 0.5) / 0.05
        tail = self.t > 0.55
        e[tail] = 7.0 + 0.2 * np.sin(2 * np.pi * (self.t[tail] - 0.55) / 0.01)
        self.e = e
        self.count = np.where((self.t >= 0.5) & (self.t <= 0.55), 3.0, 0.0)

    def test_contact_times(self):
        self.assertAlmostEqual(obs.first_contact_time(self.t, self.count), 0.5, delta=1e-12)
        self.assertAlmostEqual(obs.last_contact_time(self.t, self.count), 0.55, delta=1e-12)
        self.assertIsNone(obs.first_contact_time(self.t, np.zeros_like(self.t)))
        force = np.where(self.t >= 0.25, -1e-3, 0.0)  # sign does not matter, size does
        self.assertAlmostEqual(obs.first_contact_time(self.t, force), 0.25, delta=1e-12)
        self.assertIsNone(obs.first_contact_time(self.t, force, threshold=0.01))

    def test_energy_consumed_with_end_window(self):
        out = obs.impact_energy(self.t, self.e, 0.5, window=0.1)
        # The last 0.1 s (0.9..1.0 s inclusive) holds 10 whole periods plus one sample at a
        # zero of the sine: mean 7 J to float precision.
        self.assertAlmostEqual(out["energy_before"], 10.0, delta=1e-12)
        self.assertAlmostEqual(out["energy_after"], 7.0, delta=1e-9)
        self.assertAlmostEqual(out["consumed"], 3.0, delta=1e-9)
        self.assertEqual(out["n_before"], 100)

    def test_energy_consumed_after_last_contact(self):
        out = obs.impact_energy(self.t, self.e, 0.5, 0.55, window=0.05)
        self.assertAlmostEqual(out["energy_after"], 7.0, delta=1e-9)
        self.assertAlmostEqual(out["consumed"], 3.0, delta=1e-9)
        self.assertEqual(out["n_after"], 50)

    def test_errors(self):
        with self.assertRaisesRegex(ValueError, "before the first contact"):
            obs.impact_energy(self.t, self.e, 0.0)
        with self.assertRaisesRegex(ValueError, "first contact"):
            obs.impact_energy(self.t, self.e, None)
        with self.assertRaisesRegex(ValueError, "empty"):
            obs.impact_energy([], [], 0.1)
        with self.assertRaisesRegex(ValueError, "finite"):
            obs.impact_energy([0, 1, 2], [1, math.nan, 1], 1.5)


BROKEN = """time,x,y,z,id_a,id_b,mode,sigma_max,tau_max
0.001,0,0,0.03,1,2,tensile,1e8,1e6
0.002,0,0,0.01,1,3,shear,1e7,2e7
0.002,0,0,0.04,2,3,tensile,1e8,1e6
0.003,0,0,0.10,3,4,tensile,1e8,1e6
0.004,0.5,0,0.02,4,99,separation,0,0
"""


class BreakSummaryTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.tmp.name, "broken_bonds.csv")
        with open(self.path, "w") as f:
            f.write(BROKEN)
        self.materials = {1: "lower_skin", 2: "lower_skin", 3: "inner_pulp", 4: "upper_skin"}

    def tearDown(self):
        self.tmp.cleanup()

    def test_counts_and_location(self):
        out = obs.break_summary(self.path, self.materials, axis=2, edges=[0.0, 0.025, 0.05, 0.2])
        self.assertEqual(out["total"], 5)
        self.assertEqual(out["by_mode"], {"separation": 1, "shear": 1, "tensile": 3})
        self.assertEqual(out["by_pair"], {"inner_pulp-lower_skin": 2, "lower_skin-lower_skin": 1,
                                          "inner_pulp-upper_skin": 1, "unknown": 1})
        # z sorted: 0.01, 0.02, 0.03, 0.04, 0.10. Linear-interpolated quantiles: median 0.03;
        # 10 %: position 0.4 -> 0.01 + 0.4 * 0.01 = 0.014; 90 %: 3.6 -> 0.04 + 0.6 * 0.06.
        loc = out["location"]
        self.assertEqual(loc["axis"], "z")
        self.assertAlmostEqual(loc["median"], 0.03, delta=1e-15)
        self.assertAlmostEqual(loc["q10"], 0.014, delta=1e-15)
        self.assertAlmostEqual(loc["q90"], 0.076, delta=1e-15)
        self.assertEqual(out["histogram"]["counts"], [2, 2, 1])
        self.assertAlmostEqual(out["first_time"], 0.001)
        self.assertAlmostEqual(out["last_time"], 0.004)

    def test_bonds_broken_until_a_time(self):
        out = obs.break_summary(self.path, self.materials, until=0.002)
        self.assertEqual(out["by_pair_until"], {"inner_pulp-lower_skin": 2,
                                                "lower_skin-lower_skin": 1})
        self.assertNotIn("by_pair_until", obs.break_summary(self.path, self.materials))

    def test_other_axis_folder_and_no_materials(self):
        out = obs.break_summary(self.tmp.name, None, axis="x")
        self.assertEqual(out["by_pair"], {"unknown": 5})
        self.assertAlmostEqual(out["location"]["median"], 0.0)
        # x sorted: 0, 0, 0, 0, 0.5; 90 %: position 3.6 -> 0 + 0.6 * 0.5 = 0.3.
        self.assertAlmostEqual(out["location"]["q90"], 0.3, delta=1e-15)

    def test_header_only(self):
        with open(self.path, "w") as f:
            f.write(BROKEN.splitlines()[0] + "\n")
        out = obs.break_summary(self.path, self.materials, edges=[0, 1])
        self.assertEqual(out["total"], 0)
        self.assertEqual(out["by_mode"], {})
        self.assertTrue(math.isnan(out["location"]["median"]))
        self.assertEqual(out["histogram"]["counts"], [0])
        self.assertIsNone(out["first_time"])

    def test_missing_column(self):
        with open(self.path, "w") as f:
            f.write("time,x,y,z,id_a,id_b\n0,0,0,0,1,2\n")
        with self.assertRaisesRegex(ValueError, "mode"):
            obs.break_summary(self.path, self.materials)


class MaterialsFromSnapshotTest(unittest.TestCase):
    def setUp(self):
        import h5py

        self.tmp = tempfile.TemporaryDirectory()
        self.path = os.path.join(self.tmp.name, "snapshots.h5")
        with h5py.File(self.path, "w") as f:
            # Written in the layout of postproc/FORMAT.md; the later snapshot has other
            # materials so that the test sees which one was read.
            for step, mats in ((20, [0, 0, 0]), (10, [0, 2, 1])):
                g = f.create_group(f"step_{step:010d}")
                g.attrs["step"] = step
                g.attrs["time"] = step * 1e-4
                g.create_dataset("id", data=np.array([5, 6, 9], dtype=np.uint64))
                g.create_dataset("material", data=np.array(mats, dtype=np.int32))

    def tearDown(self):
        self.tmp.cleanup()

    def test_names_from_list_dict_and_default(self):
        names = ["lower_skin", "upper_skin", "inner_pulp"]
        self.assertEqual(obs.materials_from_snapshot(self.path, names),
                         {5: "lower_skin", 6: "inner_pulp", 9: "upper_skin"})
        self.assertEqual(obs.materials_from_snapshot(self.tmp.name, {0: "a", 1: "b", 2: "c"}),
                         {5: "a", 6: "c", 9: "b"})
        self.assertEqual(obs.materials_from_snapshot(self.path),
                         {5: "material_0", 6: "material_2", 9: "material_1"})
        self.assertEqual(obs.materials_from_snapshot(self.path, names, step=20),
                         {5: "lower_skin", 6: "lower_skin", 9: "lower_skin"})

    def test_errors(self):
        with self.assertRaisesRegex(ValueError, "no name"):
            obs.materials_from_snapshot(self.path, ["only_one"])
        with self.assertRaisesRegex(ValueError, "step 30"):
            obs.materials_from_snapshot(self.path, step=30)


if __name__ == "__main__":
    unittest.main()
