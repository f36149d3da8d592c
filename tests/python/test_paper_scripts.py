#!/usr/bin/python3
"""Tests of the pure parts of runs/paper/rate_study.py and runs/paper/sensitivity.py.

No simulation runs: the variation list is checked against the INPUTS.md values read here
independently (data/material_inputs.csv), the convergence verdict and the change columns
against hand-computed numbers, and the Markdown writer against its expected text.

    /usr/bin/python3 -m unittest tests/python/test_paper_scripts.py
"""

import csv
import json
import os
import sys
import tempfile
import unittest

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "runs", "paper"))

import cases  # noqa: E402
import rate_study as rs  # noqa: E402
import runner  # noqa: E402
import sensitivity as sens  # noqa: E402


def csv_value(quantity, material):
    with open(os.path.join(ROOT, "runs", "paper", "data", "material_inputs.csv"),
              newline="") as f:
        for r in csv.DictReader(f):
            if r["quantity"] == quantity and r["material"] == material:
                return float(r["value"])
    raise KeyError((quantity, material))


class RateStudyFunctions(unittest.TestCase):
    def test_paper_speeds(self):
        # 5 mm/min and 10 mm/min in m/s, written out by hand.
        self.assertAlmostEqual(rs.PAPER_SPEED["bending"], 8.3333333e-5, delta=1e-11)
        self.assertAlmostEqual(rs.PAPER_SPEED["compression"], 1.6666667e-4, delta=1e-11)

    def test_default_speeds_are_the_resolution_speed_half_and_quarter(self):
        res = cases.Resolution(bending_speed=0.4, compression_speed=0.2)
        self.assertEqual(rs.default_speeds(res, "bending"), [0.4, 0.2, 0.1])
        self.assertEqual(rs.default_speeds(res, "compression"), [0.2, 0.1, 0.05])

    def test_with_speed_changes_only_that_speed(self):
        res = cases.Resolution()
        r = rs.with_speed(res, "compression", 0.01)
        self.assertEqual(r.compression_speed, 0.01)
        self.assertEqual(r.bending_speed, res.bending_speed)
        self.assertEqual(r.dt_fraction, res.dt_fraction)

    def test_changes_vs_slower_in_any_order(self):
        speeds = [0.25, 1.0, 0.5]
        peaks = [100.0, 110.0, 102.0]
        ch = rs.changes_vs_slower(speeds, peaks)
        self.assertIsNone(ch[0])                       # slowest
        self.assertAlmostEqual(ch[2], 0.02, places=12)  # 102 vs 100
        self.assertAlmostEqual(ch[1], 8.0 / 102.0, places=12)

    def test_changes_with_a_missing_peak(self):
        ch = rs.changes_vs_slower([1.0, 0.5, 0.25], [10.0, None, 9.0])
        self.assertEqual(ch, [None, None, None])

    def _rows(self, peak_fast, peak_half, ke=0.01, node=2, error=None):
        return [{"node": node, "speed": 0.5, "peak_force": peak_fast,
                 "kinetic_max_over_work": ke, "error": error},
                {"node": node, "speed": 0.25, "peak_force": peak_half,
                 "kinetic_max_over_work": ke / 2, "error": None},
                {"node": node, "speed": 0.125, "peak_force": 1.0,  # far off: must not matter
                 "kinetic_max_over_work": 0.0, "error": None}]

    def test_verdict_pass(self):
        line = rs.verdict("bending", 0.5, self._rows(101.9, 100.0))
        self.assertTrue(line.startswith("PASS"), line)
        self.assertIn("+1.90 %", line)
        self.assertIn("1 % (small", line)

    def test_verdict_fail_shows_the_number(self):
        line = rs.verdict("bending", 0.5, self._rows(97.0, 100.0) +
                          self._rows(100.5, 100.0, node=6))
        self.assertTrue(line.startswith("FAIL"), line)
        self.assertIn("node 2: -3.00 %", line)
        self.assertIn("node 6: +0.50 %", line)
        self.assertIn("max 3.00 %", line)

    def test_verdict_kinetic_energy_not_small(self):
        line = rs.verdict("compression", 0.5, self._rows(100.0, 100.0, ke=0.2))
        self.assertTrue(line.startswith("PASS"))
        self.assertIn("20 % (NOT small", line)

    def test_verdict_warns_when_nothing_broke(self):
        rows = self._rows(100.0, 100.0)
        self.assertNotIn("WARNING", rs.verdict("bending", 0.5, rows))
        rows[0]["bonds_broken"] = 0
        self.assertIn("WARNING: no bond broke at node(s) 2", rs.verdict("bending", 0.5, rows))

    def test_verdict_not_tested_without_the_half_speed(self):
        rows = [r for r in self._rows(100.0, 100.0) if r["speed"] != 0.25]
        self.assertTrue(rs.verdict("bending", 0.5, rows).startswith("NOT TESTED"))

    def test_verdict_failed_run_is_a_failure_when_others_ran(self):
        rows = self._rows(100.0, 100.0) + self._rows(None, 100.0, node=6, error="boom")
        line = rs.verdict("bending", 0.5, rows)
        self.assertTrue(line.startswith("FAIL"), line)
        self.assertIn("node(s) 6", line)

    def test_study_rows(self):
        results = [(0.25, {"test": "compression", "node": 8, "peak_force": 100.0, "steps": 10}),
                   (0.5, {"test": "compression", "node": 8, "peak_force": 103.0, "steps": 5})]
        rows = rs.study_rows(results)
        self.assertEqual([r["speed"] for r in rows], [0.5, 0.25])  # fastest first
        self.assertAlmostEqual(rows[0]["change_vs_slower"], 0.03, places=12)
        self.assertIsNone(rows[1]["change_vs_slower"])
        self.assertAlmostEqual(rows[0]["speed_over_paper"], 0.5 / (10e-3 / 60), places=6)

    def test_markdown_table(self):
        text = rs.markdown_table(["a", "b"], [[1, None], ["x|y", 2.5]])
        self.assertEqual(text, "| a | b |\n|---|---|\n| 1 |  |\n| x\\|y | 2.5 |")

    def test_load_params(self):
        self.assertEqual(rs.load_params(None), cases.table1_parameters())
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "best.json")
            with open(p, "w") as f:
                f.write('{"deck_parameters": {"kn_lower": 3e12}}')
            self.assertEqual(rs.load_params(p), {"kn_lower": 3e12})
            with open(p, "w") as f:
                f.write('{"parameters": {}}')
            with self.assertRaises(ValueError):
                rs.load_params(p)


class SensitivityFunctions(unittest.TestCase):
    def setUp(self):
        self.m = cases.material_parameters()
        self.g = cases.stalk_geometry()
        self.v = {x.name: x for x in sens.variations(self.m, self.g)}

    def test_names(self):
        want = ["baseline"] + [f"{g}_{t}" for g in ("contact_moduli", "densities", "restitution",
                                                     "friction", "rolling_friction")
                               for t in ("x2", "x0.5")] + ["internode_lengths_x2"]
        self.assertEqual([x.name for x in sens.variations(self.m, self.g)], want)

    def test_every_uncited_input_is_varied_or_explained(self):
        varied = {k for keys in sens.GROUPS.values() for k in keys}
        self.assertEqual(varied | set(sens.NOT_VARIED), set(self.m))
        self.assertFalse(varied & set(sens.NOT_VARIED))

    def test_baseline_is_the_inputs(self):
        self.assertEqual(self.v["baseline"].materials, self.m)
        self.assertEqual(self.v["baseline"].geometry, self.g)

    def test_contact_moduli(self):
        # INPUTS.md values read from the CSV here, not through cases.py.
        e_lower = csv_value("contact_youngs_modulus", "lower_skin")
        e_pulp = csv_value("contact_youngs_modulus", "inner_pulp")
        m2 = self.v["contact_moduli_x2"].materials
        mh = self.v["contact_moduli_x0.5"].materials
        self.assertAlmostEqual(m2["E_lower"], 2 * e_lower, delta=1e-6 * e_lower)
        self.assertAlmostEqual(mh["E_pulp"], 0.5 * e_pulp, delta=1e-6 * e_pulp)
        for k in set(self.m) - {"E_lower", "E_upper", "E_pulp"}:
            self.assertEqual(m2[k], self.m[k], k)

    def test_restitution_cap(self):
        e_ss = csv_value("restitution", "skin-steel")  # 0.48: x2 = 0.96 > 0.95
        m2 = self.v["restitution_x2"].materials
        self.assertEqual(m2["e_skin_steel"], 0.95)
        self.assertAlmostEqual(m2["e_skin_skin"], 2 * csv_value("restitution", "skin-skin"))
        self.assertTrue(all(m2[k] <= 0.95 for k in sens.GROUPS["restitution"]))
        self.assertTrue(any("e_skin_steel" in n for n in self.v["restitution_x2"].notes))
        self.assertAlmostEqual(self.v["restitution_x0.5"].materials["e_skin_steel"], e_ss / 2)

    def test_lengths_x2_leave_the_sections(self):
        g = self.v["internode_lengths_x2"].geometry
        want = [2e-3 * csv_value("internode_length", f"internode_{n}") for n in range(1, 11)]
        for a, b in zip(g["lengths"], want):
            self.assertAlmostEqual(a, b, delta=1e-12)
        self.assertEqual(g["long"], self.g["long"])
        self.assertEqual(self.v["internode_lengths_x2"].materials, self.m)
        self.assertNotEqual(self.g["lengths"], g["lengths"])  # the input was not modified

    def test_group_of(self):
        self.assertEqual(sens.group_of("rolling_friction_x0.5"), "rolling_friction")
        self.assertEqual(sens.group_of("internode_lengths_x2"), "internode_lengths")

    def test_changes(self):
        base = {"a": {"value": 2.0}, "b": {"value": 4.0}, "c": {"value": 1.0}}
        var = {"a": {"value": 2.5}, "b": {"error": "x"}, "c": {"value": 1.0}}
        self.assertEqual(sens.changes(base, var), {"a": 0.25, "b": None, "c": 0.0})

    def test_group_sentence(self):
        s = sens.group_sentence("friction", [("friction_x2", "bending_node2_r1", 0.05),
                                             ("friction_x0.5", "impact_node6_r1", -0.123),
                                             ("friction_x0.5", "compression_node2_r1", None)])
        self.assertIn("max |change| 12.30 %", s)
        self.assertIn("impact_node6_r1, friction_x0.5: -12.30 %", s)
        self.assertIn("no value for compression_node2_r1", s)

    def test_geometry_deck_differs_only_in_lengths(self):
        c = cases.Case("bending", 2, 1)
        p = cases.table1_parameters()
        d0 = sens._DECKS.deck(c, p, cases.DEFAULT, materials=self.m)
        self.assertEqual(d0, cases.deck(c, p, cases.DEFAULT, materials=self.m))
        sens._DECKS.local.geometry = self.v["internode_lengths_x2"].geometry
        try:
            d2 = sens._DECKS.deck(c, p, cases.DEFAULT, materials=self.m)
        finally:
            sens._DECKS.local.geometry = None
        diff = [(a, b) for a, b in zip(d0.splitlines(), d2.splitlines()) if a != b]
        self.assertEqual(len(diff), 1, diff)
        self.assertTrue(diff[0][0].startswith("internode_lengths"))
        self.assertIn('"300 mm"', diff[0][1])  # internode 2: 150 mm x 2


class RunnerReuse(unittest.TestCase):
    """run_case reuses a case folder only for the same deck text and the same executable: a
    rebuilt stalkdem (here: a stand-in script that fails, so a rerun shows as an 'error')
    gets no result of another build."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.exe = os.path.join(self.tmp.name, "stalkdem")
        self._write_exe("v1")
        self.case = cases.Case("impact", 2, 1)
        self.params = cases.table1_parameters()

    def tearDown(self):
        self.tmp.cleanup()

    def _write_exe(self, tag):
        with open(self.exe, "w") as f:
            f.write(f"#!/bin/sh\n# {tag}\nexit 3\n")
        os.chmod(self.exe, 0o755)

    def _store(self, **fields):
        """A finished result.json as run_case would leave it, for the current deck."""
        run_dir = os.path.join(self.tmp.name, "runs", self.case.name)
        os.makedirs(run_dir, exist_ok=True)
        import hashlib
        text = cases.deck(self.case, self.params, cases.DEFAULT)
        result = {"value": 1.25, "deck_sha256": hashlib.sha256(text.encode()).hexdigest()}
        result.update(fields)
        with open(os.path.join(run_dir, "result.json"), "w") as f:
            json.dump(result, f)

    def _run(self):
        return runner.run_case(self.case, self.params, cases.DEFAULT,
                               os.path.join(self.tmp.name, "runs"), self.exe)

    def test_same_deck_and_executable_is_reused(self):
        self._store(stalkdem_sha256=runner.executable_sha256(self.exe),
                    reduction=runner.REDUCTION)
        r = self._run()
        self.assertTrue(r.get("reused"))
        self.assertEqual(r["value"], 1.25)

    def test_other_executable_is_rerun(self):
        self._store(stalkdem_sha256=runner.executable_sha256(self.exe))
        self._write_exe("v2, rebuilt")
        r = self._run()
        self.assertFalse(r.get("reused", False))
        self.assertIn("error", r)

    def test_result_without_an_executable_hash_is_rerun(self):
        self._store()
        self.assertIn("error", self._run())

    def test_result_of_an_older_reduction_is_reduced_again_not_rerun(self):
        self._store(stalkdem_sha256=runner.executable_sha256(self.exe))  # no "reduction"
        run_dir = os.path.join(self.tmp.name, "runs", self.case.name)
        calls = []

        def fake_reduce(case, where):
            calls.append(where)
            return {"value": 2.5}
        real, runner._reduce = runner._reduce, fake_reduce
        try:
            r = self._run()
            again = self._run()  # now stored with the current reduction: nothing to do
        finally:
            runner._reduce = real
        self.assertTrue(r.get("reused"))
        self.assertEqual((r["value"], r["reduction"]), (2.5, runner.REDUCTION))
        self.assertEqual(calls, [run_dir])
        self.assertEqual(again["value"], 2.5)
        with open(os.path.join(run_dir, "result.json")) as f:
            self.assertEqual(json.load(f)["reduction"], runner.REDUCTION)

    def test_older_reduction_without_its_files_is_rerun(self):
        self._store(stalkdem_sha256=runner.executable_sha256(self.exe))
        with open(os.devnull, "w") as null:
            stderr, sys.stderr = sys.stderr, null
            try:
                r = self._run()  # no timeseries.csv to reduce: the stand-in runs (and fails)
            finally:
                sys.stderr = stderr
        self.assertIn("error", r)

    def test_hash_follows_the_file(self):
        h1 = runner.executable_sha256(self.exe)
        self._write_exe("v2, rebuilt")  # another size too: coarse file clocks cannot hide it
        self.assertNotEqual(h1, runner.executable_sha256(self.exe))
        self.assertIsNone(runner.executable_sha256(os.path.join(self.tmp.name, "missing")))


class FirstFracturePeak(unittest.TestCase):
    """observables.first_fracture_peak: the load at the first drop of 10 % below the running
    maximum, armed above 10 N; the overall maximum when the load never drops that far."""

    def test_first_drop_decides(self):
        import observables
        # 100 N, then 85 N (15 % below): the first fracture is at 100 N although 150 N follows.
        self.assertEqual(observables.first_fracture_peak([0, 50, 100, 85, 150, 20]), 100)

    def test_small_dips_and_unarmed_drops_do_not_count(self):
        import observables
        # 95 is only 5 % below 100; the drop from 8 to 1 N happens before the rule is armed.
        self.assertEqual(observables.first_fracture_peak([0, 8, 1, 100, 95, 120, 60]), 120)

    def test_no_fracture_is_the_maximum(self):
        import observables
        self.assertEqual(observables.first_fracture_peak([0, 10, 20, 30, 40]), 40)

    def test_with_bond_counts_only_a_drop_with_bonds_broken_is_a_fracture(self):
        import observables
        force = [0, 40, 30, 100, 80, 150, 20]
        # The 40 -> 30 N and 100 -> 80 N drops break no bond (contact settling, ringing).
        bonds = [0, 0, 0, 0, 0, 0, 7]
        self.assertEqual(observables.first_fracture_peak(force), 40)
        self.assertEqual(observables.first_fracture_peak(force, bonds_broken=bonds), 150)
        # Bonds broken before the running maximum do not make a later dip a fracture.
        self.assertEqual(observables.first_fracture_peak(
            force, bonds_broken=[0, 2, 2, 2, 3, 3, 9]), 100)

    def test_press_reduction_keeps_the_first_fracture_and_where_it_lies(self):
        import numpy as np
        # The press moves down 0.1 mm a sample and touches the specimen at the second sample;
        # the first fracture (bonds break after it) is at 0.2 mm of travel, 120 N, and the
        # crushed bed then re-loads to 300 N at the end of the travel.
        force = np.array([0.0, 50.0, 120.0, 60.0, 200.0, 300.0])
        n = len(force)
        ts = {"time": 0.01 * np.arange(n), "press_fz": force, "press_dz": -1e-4 * np.arange(n),
              "press_work_on_particles": np.linspace(0.0, 1.0, n),
              "kinetic_translational": np.zeros(n), "kinetic_rotational": np.zeros(n),
              "bonds_broken": np.array([0, 0, 0, 4, 4, 9])}
        with tempfile.TemporaryDirectory() as d:
            r = runner.reduce_press(ts, d)
        self.assertEqual((r["value"], r["first_fracture_peak"]), (300.0, 120.0))
        self.assertAlmostEqual(r["displacement_at_first_fracture"], 1e-4)
        self.assertAlmostEqual(r["first_fracture_drop_time"], 0.03)  # the load had fallen
        self.assertTrue(r["peak_at_travel_end"])

    def test_index_is_the_sample_of_that_load(self):
        import observables
        force = [0, 40, 30, 100, 80, 150, 20]
        self.assertEqual(observables.first_fracture_samples(force)[0], 1)
        self.assertEqual(observables.first_fracture_samples(force, bonds_broken=[0] * 6 + [7])[0],
                         5)
        self.assertEqual(observables.first_fracture_samples([0, 10, 20, 30, 40])[0], 4)
        self.assertIsNone(observables.first_fracture_samples([])[0])
        self.assertEqual(observables.first_fracture_samples(force), (1, 2))
        self.assertEqual(observables.first_fracture_samples([0, 10, 20, 30, 40]), (4, None))
        self.assertEqual(observables.first_fracture_samples([]), (None, None))
        self.assertEqual(observables.first_fracture_peak([]), 0.0)


class StopAfterFirstFracture(unittest.TestCase):
    """cases.Resolution.stop_after_first_fracture: the press decks' [stop] becomes the
    first-fracture form, with the drop and arming load of observables.first_fracture_samples
    (a larger arming load or drop in the deck would only stop later; a smaller one could stop
    a run before the reading has seen its fracture)."""

    def stop_table(self, text):
        return text[text.index("[stop]"):]

    def test_press_decks_stop_after_the_first_fracture(self):
        import inspect
        import observables
        defaults = inspect.signature(observables.first_fracture_samples).parameters
        res = cases.Resolution(stop_after_first_fracture=0.3e-3)
        for test, speed in (("bending", res.bending_speed),
                            ("compression", res.compression_speed)):
            stop = self.stop_table(cases.deck(cases.Case(test, 6, 1), cases.table1_parameters(),
                                              res))
            self.assertIn(f"first_fracture_drop = {defaults['drop'].default:g}\n", stop)
            self.assertIn(f"min_peak = {defaults['arm'].default:g} ", stop)
            self.assertNotIn("fraction =", stop)
            hold = float(stop.split("hold_time = ")[1].split()[0])
            self.assertAlmostEqual(hold * speed, 0.3e-3, delta=1e-9)

    def test_by_default_the_press_stops_at_half_its_peak(self):
        stop = self.stop_table(cases.deck(cases.Case("compression", 6, 1),
                                          cases.table1_parameters()))
        self.assertIn("fraction = 0.5\n", stop)
        self.assertIn("min_peak = 50 ", stop)
        self.assertNotIn("first_fracture_drop", stop)

    def test_calibrate_stops_only_runs_scored_by_the_first_fracture(self):
        import calibrate
        ff = calibrate.calibration_resolution(1.0, "first-fracture")
        self.assertEqual((ff.particle_radius, ff.stop_after_first_fracture), (1e-3, 0.3e-3))
        peak = calibrate.calibration_resolution(2.0, "peak")
        self.assertEqual((peak.particle_radius, peak.stop_after_first_fracture), (2e-3, None))
        self.assertEqual(peak, cases.CALIBRATION)


class ContactModuliOfASet(unittest.TestCase):
    """A parameter set may carry the contact moduli its bonds were calibrated with (E_lower,
    E_upper, E_pulp); every deck made from it then uses them, and a set without them uses
    INPUTS.md's softened values."""

    @staticmethod
    def youngs(text, material):
        block = text.split(f'name = "{material}"\n', 1)[1]
        return float(block.split("youngs_modulus = ", 1)[1].split()[0])

    def test_set_without_moduli_takes_the_inputs(self):
        text = cases.deck(cases.Case("compression", 8, 1), cases.table1_parameters())
        self.assertEqual(self.youngs(text, "upper_skin"),
                         csv_value("contact_youngs_modulus", "upper_skin"))

    def test_set_moduli_replace_the_inputs_in_every_test(self):
        p = dict(cases.table1_parameters(), E_lower=1.5e8, E_upper=1.25e8, E_pulp=4.5e7)
        for test in cases.TESTS:
            text = cases.deck(cases.Case(test, 2, 1), p)
            self.assertEqual(self.youngs(text, "lower_skin"), 1.5e8)
            self.assertEqual(self.youngs(text, "upper_skin"), 1.25e8)
            self.assertEqual(self.youngs(text, "inner_pulp"), 4.5e7)
            self.assertEqual(self.youngs(text, "steel"), 2.08e11)

    def test_measured_moduli_are_the_high_column(self):
        with open(os.path.join(ROOT, "runs", "paper", "data", "material_inputs.csv"),
                  newline="") as f:
            high = {r["material"]: float(r["high"]) for r in csv.DictReader(f)
                    if r["quantity"] == "contact_youngs_modulus"}
        got = cases.measured_contact_moduli()
        self.assertEqual(got, {"E_lower": 163.4e6, "E_upper": 163.4e6, "E_pulp": 48.44e6})
        self.assertEqual(got["E_pulp"], high["inner_pulp"])

    def test_calibration_keys_its_run_folders_by_the_moduli(self):
        import calibrate
        soft = calibrate.full_params(cases.table1_parameters())
        stiff = calibrate.full_params(dict(cases.table1_parameters(),
                                           **cases.measured_contact_moduli()))
        self.assertNotEqual(calibrate.calibration.param_key(soft),
                            calibrate.calibration.param_key(stiff))
        self.assertNotEqual(cases.deck(cases.Case("impact", 6, 1), soft),
                            cases.deck(cases.Case("impact", 6, 1), stiff))


class ParticleRadius(unittest.TestCase):
    """Resolution.particle_radius writes the stalk's radius and rescales the set so a section
    keeps its strength, fracture energy per area and bond-chain modulus (hand-computed here)."""

    def test_paper_radius_leaves_the_set_and_deck_alone(self):
        p = cases.table1_parameters()
        self.assertIs(cases.rescaled_for_radius(p, 2e-3), p)
        text = cases.deck(cases.Case("bending", 4, 1), p)
        self.assertIn('\nradius = "2 mm"', text)

    def test_half_radius_scales_lengths_and_stiffness(self):
        p = cases.table1_parameters()
        q = cases.rescaled_for_radius(p, 1e-3)
        for m in ("lower", "upper", "pulp"):
            self.assertAlmostEqual(q[f"rb_{m}"], 0.55e-3, places=12)
            self.assertAlmostEqual(q[f"rca_{m}"], 3e-3, places=12)
            self.assertAlmostEqual(q[f"kn_{m}"] / p[f"kn_{m}"], 2.0, places=12)
            self.assertAlmostEqual(q[f"ks_{m}"] / p[f"ks_{m}"], 2.0, places=12)
            self.assertEqual(q[f"sn_{m}"], p[f"sn_{m}"])  # measured stresses stay
            # Strength per section area sigma_c rb^2 / R^2 and modulus kn rb^2 / R unchanged.
            self.assertAlmostEqual(q[f"rb_{m}"] ** 2 / 1e-3 ** 2, p[f"rb_{m}"] ** 2 / 2e-3 ** 2)
            self.assertAlmostEqual(q[f"kn_{m}"] * q[f"rb_{m}"] ** 2 / 1e-3,
                                   p[f"kn_{m}"] * p[f"rb_{m}"] ** 2 / 2e-3, delta=1e-6 * p[f"kn_{m}"])
        self.assertAlmostEqual(q["rc_bond"], 2e-3, places=12)

    def test_fine_deck_has_the_radius_and_the_rescaled_bonds(self):
        import dataclasses
        res = dataclasses.replace(cases.DEFAULT, particle_radius=1e-3)
        text = cases.deck(cases.Case("compression", 8, 1), cases.table1_parameters(), res)
        self.assertIn('\nradius = "1 mm"', text)
        self.assertIn('disk_radius = "0.55 mm"', text)
        self.assertIn('[bonding]\ncontact_radius = "2 mm"', text)


class SkinPulpPairRows(unittest.TestCase):
    """A set may give the lower or upper skin-pulp bonds their own kn, rb or gf; every other
    property, and the pair whenever the set says nothing, stays the pulp row's (Table 1)."""

    @staticmethod
    def bonds(text):
        import tomllib
        return {tuple(b["materials"]): b for b in tomllib.loads(text)["bonds"]}

    def test_pair_value_reaches_only_its_pair(self):
        import calibrate
        p = calibrate.full_params({"rb_lower_pulp": 1.5e-3, "kn_lower_pulp": 2e9})
        self.assertEqual(p["ks_lower_pulp"], 2e8)  # ks = SHEAR_RATIO x kn, as every row
        b = self.bonds(cases.deck(cases.Case("bending", 2, 1), p))
        lp, up = b[("lower_skin", "inner_pulp")], b[("upper_skin", "inner_pulp")]
        pulp = b[("inner_pulp", "inner_pulp")]
        self.assertEqual((lp["disk_radius"], lp["normal_stiffness"]), ("1.5 mm", 2e9))
        self.assertEqual(lp["critical_shear_stress"], pulp["critical_shear_stress"])
        self.assertEqual(up, pulp | {"materials": up["materials"]})
        self.assertEqual(pulp["disk_radius"], "1.1 mm")

    def test_no_pair_keys_means_the_pulp_row(self):
        b = self.bonds(cases.deck(cases.Case("bending", 2, 1), cases.table1_parameters()))
        pulp = b[("inner_pulp", "inner_pulp")]
        for skin in ("lower_skin", "upper_skin"):
            self.assertEqual(b[(skin, "inner_pulp")], pulp | {"materials": [skin, "inner_pulp"]})

    def test_pair_values_rescale_with_the_radius(self):
        p = cases.table1_parameters() | {"rb_lower_pulp": 1.5e-3, "kn_lower_pulp": 2e9}
        q = cases.rescaled_for_radius(p, 1e-3)
        self.assertAlmostEqual(q["rb_lower_pulp"], 0.75e-3, places=12)
        self.assertAlmostEqual(q["kn_lower_pulp"], 4e9)
        self.assertNotIn("rb_upper_pulp", q)

    def test_a_stiffer_pair_bond_sets_the_step(self):
        # bond_dt goes as 1 / sqrt(k): a pair bond 100 x stiffer than every other shortens it
        p = cases.table1_parameters()
        m = cases.material_parameters()
        import calibrate
        kn = 100 * max(p[f"kn_{r}"] for r in cases.MATERIAL_ROWS)
        stiff = calibrate.full_params({"kn_lower_pulp": kn}, base=p)
        self.assertLess(cases._dt(stiff, m, cases.DEFAULT), cases._dt(p, m, cases.DEFAULT))

    def test_calibrated_only_when_named(self):
        import calibrate
        self.assertNotIn("rb_lower_pulp", calibrate.space().names)
        space = calibrate.space(free=["rb_lower_pulp", "gf_lower_pulp"])
        self.assertEqual(space.names, ["rb_lower_pulp", "gf_lower_pulp"])
        ends = space.to_physical([0.0, 1.0])  # the pulp row's bounds
        self.assertAlmostEqual(ends["rb_lower_pulp"], 0.5e-3, places=12)
        self.assertAlmostEqual(ends["gf_lower_pulp"], 1e5, delta=1e-6)
        with self.assertRaises(ValueError):
            calibrate.space(model="brittle", free=["gf_lower_pulp"])


class ContactModuliStudyVariants(unittest.TestCase):
    def test_variants(self):
        import contact_moduli_study as cms
        p = cases.table1_parameters()
        v = {name: (q, res, cs) for name, q, res, cs in cms.variants(p)}
        self.assertEqual(list(v)[:2], ["softened", "measured"])
        self.assertNotIn("E_upper", v["softened"][0])
        self.assertEqual(v["measured"][0]["E_upper"], 163.4e6)
        self.assertEqual(len(v["measured"][2]), 12)
        self.assertAlmostEqual(v["measured, rb_upper x 0.5"][0]["rb_upper"], 0.55e-3)
        self.assertEqual(v["measured, R = 1 mm"][1].particle_radius, 1e-3)
        self.assertEqual({c.node for c in v["measured, R = 1 mm"][2]}, {6, 8})


    def test_first_fracture_in_the_table_and_the_curves(self):
        """study.md names a first-fracture load only where it is not the largest load, and
        curves.png marks it where the run's result puts it."""
        import contact_moduli_study as cms
        out = tempfile.mkdtemp()
        # (curve, result.json): node 8 first breaks at 800 N, 1 mm, and then re-loads to
        # 2500 N; node 6 has a fracture at its largest load. The 800 N also occurs at 2 mm on
        # the re-loading branch, and the result keeps more digits than curve.csv's nine.
        curves = {"compression_node8_r1": ([(0.0, 0.0), (1e-3, 800.0), (1.5e-3, 600.0),
                                            (2e-3, 800.0), (6e-3, 2500.0)],
                                           {"first_fracture_peak": 800.0000001,
                                            "displacement_at_first_fracture": 1e-3}),
                  "compression_node6_r1": ([(0.0, 0.0), (1e-3, 900.0), (1.5e-3, 300.0)],
                                           {"first_fracture_peak": 900.0000001,
                                            "displacement_at_first_fracture": 1e-3})}
        for case, (curve, result) in curves.items():
            run = os.path.join(out, "runs", cms.folder(cms.FINE_NAME), case)
            os.makedirs(run)
            with open(os.path.join(run, "curve.csv"), "w") as f:
                f.write("displacement_m,force_N,bonds_broken\n")
                f.writelines(f"{x},{y},0\n" for x, y in curve)
            with open(os.path.join(run, "result.json"), "w") as f:
                json.dump(result, f)
        rows = [{"variant": cms.FINE_NAME, "case": "compression_node8_r1", "value": 2500.0,
                 "first_fracture_peak": 800.0000001, "bonds_broken": 9, "bonds_formed": 10,
                 "peak_at_travel_end": True, "wall_s": 1.0, "error": ""},
                {"variant": cms.FINE_NAME, "case": "compression_node6_r1", "value": 900.0000001,
                 "first_fracture_peak": 900.0000001, "bonds_broken": 3, "bonds_formed": 10,
                 "peak_at_travel_end": False, "wall_s": 1.0, "error": ""}]
        cms.write(out, rows)
        with open(os.path.join(out, "study.md")) as f:
            text = f.read()
        self.assertIn("2500 N **end** (9 broken, first fracture 800 N)", text)
        self.assertIn("900 N (3 broken)", text)
        marked = cms.plot_curves(out)
        self.assertGreater(os.path.getsize(os.path.join(out, "curves.png")), 1000)
        self.assertEqual(marked, {(cms.FINE_NAME, "compression_node8_r1"): (1.0, 800.0000001),
                                  (cms.FINE_NAME, "compression_node6_r1"): (1.0, 900.0000001)})


class CalibrationRadius(unittest.TestCase):
    """calibrate.py's evaluator runs at the resolution it is given, in folders named by the
    radius too (the paper's 2 mm keeps the old names, so finished runs are reused)."""

    def folders(self, res):
        import calibrate
        seen = []

        def fake(case, params, r, root, *rest):
            seen.append((root, r.particle_radius))
            return {"case": case.name, "value": 1.0}
        real, runner.run_case = runner.run_case, fake
        try:
            calibrate.make_evaluator((8,), res, "runs", 1, "stalkdem")([{"kn_upper": 1e11}])
        finally:
            runner.run_case = real
        return seen

    def test_radius_names_the_folders(self):
        import dataclasses
        paper = self.folders(cases.CALIBRATION)
        fine = self.folders(dataclasses.replace(cases.CALIBRATION, particle_radius=1e-3))
        self.assertEqual({r for _, r in paper}, {2e-3})
        self.assertEqual({r for _, r in fine}, {1e-3})
        self.assertEqual(len({root for root, _ in paper}), 1)
        self.assertNotEqual(paper[0][0], fine[0][0])

    def test_packing_names_the_folders_and_reaches_the_deck(self):
        import dataclasses
        rings = self.folders(cases.CALIBRATION)
        hexc = dataclasses.replace(cases.CALIBRATION, packing="hex_core")
        self.assertNotEqual(rings[0][0], self.folders(hexc)[0][0])
        case = cases.Case("compression", 8, 1)
        p = cases.table1_parameters()
        self.assertNotIn("packing", cases.deck(case, p))
        self.assertEqual(cases.deck(case, p, hexc),
                         cases.deck(case, p).replace("origin = ",
                                                     'packing = "hex_core"\norigin = ', 1))

    def test_radius_out_of_range_is_refused(self):
        import calibrate
        with self.assertRaises(SystemExit):
            with open(os.devnull, "w") as null:
                stderr, sys.stderr = sys.stderr, null
                try:
                    calibrate.main(["--out", os.path.join(tempfile.mkdtemp(), "x"),
                                    "--particle-radius", "9"])
                finally:
                    sys.stderr = stderr


class SofteningDecksAndObjective(unittest.TestCase):
    """cases.py writes the softening bond only for a set with fracture energies, and
    calibrate.py's objective adds its no-fracture penalty only to the press cases that ended
    without a fracture peak."""

    def deck(self, params):
        return cases.deck(cases.Case("bending", 6, 1), params)

    def test_brittle_set_writes_no_softening(self):
        text = self.deck(cases.table1_parameters())
        self.assertNotIn("softening_bond", text)
        self.assertNotIn("fracture_energy", text)

    def test_softening_set_writes_model_and_one_energy_per_bond_row(self):
        p = dict(cases.table1_parameters(), gf_lower=2e4, gf_upper=5e4, gf_pulp=3e3)
        text = self.deck(p)
        self.assertEqual(text.count('bond_model = "softening_bond"'), 1)
        # Six Table 1 pair rows; skin-pulp rows take the pulp value, lower-upper the upper one.
        self.assertEqual(text.count("fracture_energy = "), 6)
        self.assertEqual(text.count("fracture_energy = 20000\n"), 1)
        self.assertEqual(text.count("fracture_energy = 50000\n"), 2)
        self.assertEqual(text.count("fracture_energy = 3000\n"), 3)
        head = text.split("[simulation]\n", 1)[1].split("\n[", 1)[0]
        self.assertIn('bond_model = "softening_bond"', head)

    def test_linear_law_is_written_into_the_bonding_table(self):
        def bonding(params):
            return self.deck(params).split("[bonding]\n", 1)[1].split("\n[", 1)[0]
        p = dict(cases.table1_parameters(), gf_lower=2e4, gf_upper=5e4, gf_pulp=3e3)
        self.assertNotIn("softening =", bonding(p))
        self.assertIn('softening = "linear"', bonding(dict(p, softening_law="linear")))

    def test_penalty_only_for_press_cases_without_a_fracture_peak(self):
        import calibrate
        rows = [{"node_number": "2", "impact_energy_test_J": "4", "bending_force_test_N": "200",
                 "compression_force_test_N": "1000"}]
        result = {"cases": {
            "impact_node2_r1": {"value": 3.0},                                   # 25 %
            "bending_node2_r1": {"value": 150.0, "peak_at_travel_end": True},    # 25 % + 25
            "compression_node2_r1": {"value": 1100.0, "peak_at_travel_end": False}}}  # 10 %
        plain = calibrate.row_errors(result, (2,), rows)
        self.assertEqual([round(plain[t][0], 9) for t in cases.TESTS], [25.0, 25.0, 10.0])
        steered = calibrate.row_errors(result, (2,), rows, penalty=25.0)
        self.assertEqual([round(steered[t][0], 9) for t in cases.TESTS], [25.0, 50.0, 10.0])
        objective = calibrate.make_objective((2,), rows)(result)
        self.assertAlmostEqual(objective, (25.0 + 50.0 + 10.0) / 3, places=9)

    def test_first_fracture_value_and_its_penalty(self):
        """--press-value first-fracture: a press case is scored by its first fracture load, and
        one whose load rose to the end of the travel counts as unbroken only if it never
        dropped on the way (a re-loaded bed after a fracture is not a missing fracture)."""
        import calibrate
        rows = [{"node_number": "2", "impact_energy_test_J": "4", "bending_force_test_N": "200",
                 "compression_force_test_N": "1000"}]
        result = {"cases": {
            "impact_node2_r1": {"value": 3.0},                                   # 25 %
            # broke at 220 N, then re-loaded to 300 N at the end of the travel: 10 %, no penalty
            "bending_node2_r1": {"value": 300.0, "peak_force": 300.0, "first_fracture_peak": 220.0,
                                 "peak_at_travel_end": True},
            # never dropped: 1500 N at the end of the travel is no fracture: 50 % + 25
            "compression_node2_r1": {"value": 1500.0, "peak_force": 1500.0,
                                     "first_fracture_peak": 1500.0, "peak_at_travel_end": True}}}
        first = calibrate.row_errors(result, (2,), rows, penalty=25.0,
                                     press_value="first-fracture")
        self.assertEqual([round(first[t][0], 9) for t in cases.TESTS], [25.0, 10.0, 75.0])
        peak = calibrate.row_errors(result, (2,), rows, penalty=25.0)
        self.assertEqual([round(peak[t][0], 9) for t in cases.TESTS], [25.0, 75.0, 75.0])
        objective = calibrate.make_objective((2,), rows, 25.0, "first-fracture")(result)
        self.assertAlmostEqual(objective, (25.0 + 10.0 + 75.0) / 3, places=9)
        del result["cases"]["bending_node2_r1"]["first_fracture_peak"]
        with self.assertRaisesRegex(ValueError, "no value"):  # scored as a failed run
            calibrate.make_objective((2,), rows, 25.0, "first-fracture")(result)

    def test_replicates_are_scored_by_their_mean(self):
        """--replicates 3: each Table 2 row is compared with the mean of the node's three
        simulated specimens; a replicate without a fracture peak carries the penalty, one
        without a value fails the candidate; r2 and r3 are 3 % thinner and thicker."""
        import calibrate
        rows = [{"node_number": "2", "impact_energy_test_J": "4", "bending_force_test_N": "200",
                 "compression_force_test_N": "1000"}]
        result = {"cases": {
            "impact_node2_r1": {"value": 3.0}, "impact_node2_r2": {"value": 4.0},
            "impact_node2_r3": {"value": 5.0},                                   # mean 4: 0 %
            "bending_node2_r1": {"value": 150.0}, "bending_node2_r2": {"value": 190.0},
            "bending_node2_r3": {"value": 200.0, "peak_at_travel_end": True},   # 10 % + 25
            "compression_node2_r1": {"value": 1100.0}, "compression_node2_r2": {"value": 900.0},
            "compression_node2_r3": {"value": 1300.0}}}                          # 1100: 10 %
        got = calibrate.row_errors(result, (2,), rows, penalty=25.0)
        self.assertEqual([round(got[t][0], 9) for t in cases.TESTS], [0.0, 35.0, 10.0])
        single = {"cases": {k: v for k, v in result["cases"].items() if k.endswith("_r1")}}
        got = calibrate.row_errors(single, (2,), rows, penalty=25.0)
        self.assertEqual([round(got[t][0], 9) for t in cases.TESTS], [25.0, 25.0, 10.0])
        del result["cases"]["compression_node2_r3"]["value"]
        with self.assertRaisesRegex(ValueError, "no value"):
            calibrate.make_objective((2,), rows)(result)
        res = calibrate.calibration_resolution(2.0, "peak", replicates=3)
        self.assertEqual(res.replicate_scatter, (1.0, 0.97, 1.03))
        self.assertIsNone(calibrate.calibration_resolution(2.0).replicate_scatter)
        with self.assertRaisesRegex(ValueError, "replicates"):
            calibrate.calibration_resolution(2.0, replicates=2)
        # Replicate 1 is the single specimen's deck, so the runs of one are reused.
        p = cases.table1_parameters()
        c = cases.Case("compression", 6, 1)
        self.assertEqual(cases.deck(c, p, res), cases.deck(c, p, cases.CALIBRATION))
        self.assertNotEqual(cases.deck(cases.Case("compression", 6, 2), p, res),
                            cases.deck(c, p, res))

    def test_first_fracture_refuses_a_log_written_without_it(self):
        import calibrate
        out = tempfile.mkdtemp()
        with open(os.path.join(out, "candidates.jsonl"), "w") as f:
            f.write(json.dumps({"key": "a", "params": {}, "result": {"cases": {
                "impact_node6_r1": {"value": 1.0},
                "bending_node6_r1": {"value": 100.0}}}}) + "\n")
        self.assertEqual(calibrate.log_without_first_fracture(
            os.path.join(out, "candidates.jsonl")), [1])
        with self.assertRaises(SystemExit):
            with open(os.devnull, "w") as null:
                stderr, sys.stderr = sys.stderr, null
                try:
                    calibrate.main(["--out", out, "--press-value", "first-fracture",
                                    "--nodes", "6", "8", "--free", "kn_upper"])
                finally:
                    sys.stderr = stderr

    def test_a_run_cut_after_its_first_fracture_has_no_largest_load(self):
        import calibrate
        cut = {"value": 300.0, "peak_force": 300.0, "first_fracture_peak": 220.0,
               "stopped_after_first_fracture": True}
        self.assertEqual(calibrate.press_case_value(cut, "peak"), (None, False))
        self.assertEqual(calibrate.press_case_value(cut, "first-fracture"), (220.0, False))
        ff = cases.Resolution(stop_after_first_fracture=0.3e-3)
        self.assertTrue(runner._mark_cut({"stopped_early": True}, ff)[
            "stopped_after_first_fracture"])
        # not cut: it never fractured (whole travel), or the half-peak rule ended it
        self.assertFalse(runner._mark_cut({"stopped_early": False}, ff)[
            "stopped_after_first_fracture"])
        self.assertFalse(runner._mark_cut({"stopped_early": True}, cases.Resolution())[
            "stopped_after_first_fracture"])

    def test_peak_refuses_a_log_of_runs_cut_after_the_first_fracture(self):
        import calibrate
        out = tempfile.mkdtemp()
        log = os.path.join(out, "candidates.jsonl")
        with open(log, "w") as f:
            for cut in (False, True):
                f.write(json.dumps({"key": str(cut), "params": {}, "result": {"cases": {
                    "bending_node6_r1": {"value": 100.0, "first_fracture_peak": 90.0,
                                         "stopped_after_first_fracture": cut}}}}) + "\n")
        self.assertEqual(calibrate.log_stopped_after_first_fracture(log), [2])
        import io
        err = io.StringIO()
        with self.assertRaises(SystemExit):
            stderr, sys.stderr = sys.stderr, err
            try:
                calibrate.main(["--out", out, "--nodes", "6", "8", "--free", "kn_upper"])
            finally:
                sys.stderr = stderr
        self.assertIn("lines [2] have press runs that ended after their first fracture",
                      err.getvalue())

    def test_softening_space_adds_three_fracture_energies(self):
        import calibrate
        brittle = calibrate.space("brittle").names
        soft = calibrate.space("softening").names
        self.assertEqual(soft, brittle + ["gf_lower", "gf_upper", "gf_pulp"])

    def test_block_space_keeps_the_free_parameters_in_order(self):
        import calibrate
        block = calibrate.space("softening", ["gf_upper", "kn_upper", "rb_upper"])
        self.assertEqual(block.names, ["kn_upper", "rb_upper", "gf_upper"])
        with self.assertRaisesRegex(ValueError, "gf_upper"):
            calibrate.space("brittle", ["gf_upper"])  # the brittle model has no fracture energy

    def test_block_calibration_refuses_a_section_without_its_nodes(self):
        import calibrate
        with self.assertRaises(SystemExit):  # argparse's error: kn_lower acts on nodes 2 and 4
            with open(os.devnull, "w") as null:
                stderr, sys.stderr = sys.stderr, null
                try:
                    calibrate.main(["--out", os.path.join(tempfile.mkdtemp(), "x"),
                                    "--free", "kn_lower", "--nodes", "6", "8"])
                finally:
                    sys.stderr = stderr


if __name__ == "__main__":
    unittest.main()
