"""make modulus-curve-only on the tiny experiment, as a user runs it, and the pure helpers of
analysis/modulus_curve.py against closed forms.

Usage: modulus_curve_test.py BUILD_DIR  (run by CTest with Debian's python3)

The tiny experiment's modulus section asks for 4 amplitudes from 1e-5 to 1e-2, one cycle each:
G/G_max must fall, the damping ratio and the pore pressure ratio must rise with amplitude, and
a second make must find nothing to do.
"""
import csv
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

REPOSITORY = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPOSITORY, "analysis"))
import modulus_curve  # noqa: E402

BUILD_DIR = None  # set from the command line


class Helpers(unittest.TestCase):
    def test_hardin_drnevich_fit_recovers_its_reference_strain(self):
        amplitudes = [10 ** (-5 + 0.5 * k) for k in range(7)]
        for reference in (3e-5, 4e-4, 2e-3):
            ratios = [1 / (1 + a / reference) for a in amplitudes]
            fitted = modulus_curve.hardin_drnevich_reference_strain(amplitudes, ratios)
            self.assertAlmostEqual(fitted / reference, 1.0, places=6)

    def test_darendeli_clean_sand_at_one_atmosphere(self):
        # At p' = 1 atm the reference strain is the model's 0.0352 %, where G/G_max = 1/2;
        # damping is its minimum, 0.8005 %, at vanishing strain and grows with strain.
        [(half, _)], reference = modulus_curve.darendeli_clean_sand([3.52e-4], 101.325)
        self.assertAlmostEqual(reference, 3.52e-4, places=12)
        self.assertAlmostEqual(half, 0.5, places=12)
        curve, _ = modulus_curve.darendeli_clean_sand([1e-7, 1e-4, 1e-3, 1e-2], 101.325)
        self.assertGreaterEqual(curve[0][1], 0.008005)
        self.assertAlmostEqual(curve[0][1], 0.008005, delta=1e-4)
        damping = [h for _, h in curve]
        self.assertEqual(damping, sorted(damping))

    def test_kokusho_toyoura_gmax(self):
        # 8400 (2.17 - e)^2 / (1 + e) sqrt(p' / kPa) kPa
        expected = 8400 * (2.17 - 0.743) ** 2 / 1.743 * 10 * 1e3
        self.assertAlmostEqual(modulus_curve.kokusho_toyoura_gmax_pa(0.743, 1e5), expected,
                               delta=1e-6 * expected)


class TinyModulusCurve(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scratch = tempfile.mkdtemp(prefix="modulus_curve_test_")
        cls.experiments = os.path.join(cls.scratch, "experiments")
        os.makedirs(cls.experiments)
        shutil.copy(os.path.join(REPOSITORY, "experiments", "tiny.json"), cls.experiments)
        cls.runs = os.path.join(cls.scratch, "runs")
        cls.out = os.path.join(cls.runs, "tiny-modulus")
        cls.make_arguments = ["make", "--no-print-directory", "-C", REPOSITORY, "EXP=tiny",
                              f"RUNS={cls.runs}", f"EXPERIMENTS={cls.experiments}",
                              f"BUILD={BUILD_DIR}", "PYTHON=/usr/bin/python3"]
        # The test may run under make (make test): the parent's flags are not passed on.
        cls.environment = {k: v for k, v in os.environ.items()
                           if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS")}
        cls.done = subprocess.run(cls.make_arguments + ["-j2", "modulus-curve-only"],
                                  capture_output=True, text=True, env=cls.environment)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.scratch, ignore_errors=True)

    def setUp(self):
        self.assertEqual(self.done.returncode, 0, self.done.stderr)

    def first_cycles(self):
        with open(os.path.join(self.out, "modulus_damping.csv"), encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(list(rows[0])[:6], ["strain_amplitude", "cycle", "G_Pa", "G_over_Gmax",
                                             "damping_ratio", "pore_pressure_ratio"])
        first = [r for r in rows if r["cycle"] == "1"]
        first.sort(key=lambda r: float(r["strain_amplitude"]))
        return first

    def test_the_curve_falls_while_damping_and_pore_pressure_rise(self):
        first = self.first_cycles()
        self.assertEqual([float(r["strain_amplitude"]) for r in first], [1e-5, 2e-5, 1e-3, 1e-2])
        ratios = [float(r["G_over_Gmax"]) for r in first]
        damping = [float(r["damping_ratio"]) for r in first]
        pore = [float(r["pore_pressure_ratio"]) for r in first]
        self.assertEqual(ratios[0], 1.0)
        # G_max is elastic: the next amplitude's modulus is within 2 %.
        self.assertLess(abs(ratios[1] - 1), 0.02)
        # Damping from the last elastic amplitude (the second) on: below it, both amplitudes
        # give the small-strain damping, the same up to the scatter of 200 grains.
        for name, values, sign in (("G/G_max", ratios, -1), ("damping", damping[1:], +1),
                                   ("pore pressure ratio", pore, +1)):
            for a, b in zip(values, values[1:]):
                self.assertGreater(sign * (b - a), 0, f"{name}: {values}")
        self.assertLess(max(damping[:2]), damping[2])
        self.assertLess(ratios[-1], 0.5)
        self.assertGreater(damping[-1], 0.05)
        self.assertTrue(all(math.isfinite(float(r["G_Pa"])) for r in first))

    def test_report_figure_and_a_second_make_that_does_nothing(self):
        with open(os.path.join(self.out, "modulus_curve.md"), encoding="utf-8") as f:
            report = f.read()
        self.assertNotIn("does not hold", report)
        self.assertIn("Hardin–Drnevich", report)
        self.assertIn("Darendeli", report)
        self.assertTrue(os.path.getsize(os.path.join(self.out, "modulus_curve.png")) > 1000)
        again = subprocess.run(["make", "-n", "-f", os.path.join(self.out, "study.mk"),
                                "study-targets"], capture_output=True, text=True,
                               env=self.environment)
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertNotIn("dem-cyclic", again.stdout)

    def test_a_summary_without_its_stages_fails_in_one_line(self):
        empty = os.path.join(self.scratch, "empty")
        os.makedirs(empty, exist_ok=True)
        done = subprocess.run(
            ["/usr/bin/python3", os.path.join(REPOSITORY, "analysis", "modulus_curve.py"),
             "--config", os.path.join(self.experiments, "tiny.json"), "--out", empty,
             "--bin", os.path.join(BUILD_DIR, "bin")], capture_output=True, text=True)
        self.assertNotEqual(done.returncode, 0)
        self.assertEqual(len(done.stderr.strip().splitlines()), 1, done.stderr)
        self.assertIn("events.jsonl", done.stderr)
        self.assertFalse(os.path.exists(os.path.join(empty, "modulus_damping.csv")))


if __name__ == "__main__":
    if len(sys.argv) > 1:
        BUILD_DIR = os.path.abspath(sys.argv.pop(1))
    if not BUILD_DIR or not os.access(os.path.join(BUILD_DIR, "bin", "dem-cyclic"), os.X_OK):
        sys.exit("modulus_curve_test: give the build folder (with bin/dem-cyclic)")
    unittest.main()
