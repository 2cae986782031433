"""Unit tests of analysis/report.py's pure helpers (run by CTest with Debian's python3)."""
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "analysis"))
import report  # noqa: E402


def histogram(fractions, width=10.0):
    n = len(fractions)
    return {"fraction_paper_angle": fractions,
            "bin_deg_lo": [i * width for i in range(n)],
            "bin_deg_hi": [(i + 1) * width for i in range(n)]}


class DominantArc(unittest.TestCase):
    def test_single_direction_bin(self):
        f = [0.0] * 36
        f[5] = f[23] = 0.5  # 50-60 and its opposite 230-240
        self.assertEqual(report.dominant_arc(histogram(f)), (50.0, 60.0))

    def test_arc_through_zero_is_printed_in_0_360(self):
        f = [0.0] * 36
        for b in (17, 0, 35, 18):  # 170-180, 0-10 and the opposites 350-360, 180-190
            f[b] = 0.25
        start, end = report.dominant_arc(histogram(f))
        self.assertEqual((start, end), (170.0, 190.0))
        self.assertEqual(report.arcs_text(start, end), "170–190° / 350–10°")


class InitialLiquefaction(unittest.TestCase):
    def rows(self, later_half_cycle):
        # a stage from step 1000: reversals at 1100 and 1300, then a half-cycle to 1300 +
        # later_half_cycle; p' falls below 0.05 p'0 at step 1400
        steps = np.array([1000, 1100, 1200, 1300, 1400, 1300 + later_half_cycle, 2000.0])
        strain = np.array([0.0, 0.01, 0.0, -0.01, 0.0, 0.02, 0.0])
        p = np.array([100, 80, 60, 40, 4, 3, 2.0])
        return {"step": steps, "strain_zx": strain, "p": p}

    def test_the_cycles_to_the_onset_depend_on_nothing_after_it(self):
        # one reversal-to-reversal half-cycle of 200 steps before it: 100 of 200 is a quarter
        for later in (300.0, 600.0):
            liq = report.liquefaction(self.rows(later), 100.0)
            self.assertEqual(liq["initial"], 4)
            self.assertAlmostEqual(liq["initial_cycles"], 1.25)

    def test_the_stages_own_onset_step_comes_before_the_series_sample(self):
        # the stage found p' < 0.05 p'0 at step 1350; the first sample at or after it is 1400
        liq = report.liquefaction(self.rows(300.0), 100.0, onset_step=1350)
        self.assertEqual(liq["initial"], 4)
        self.assertAlmostEqual(liq["initial_cycles"], 1.125)

    def test_a_first_half_cycle_counts_from_the_stages_start(self):
        self.assertAlmostEqual(report.onset_cycles([1100.0], 1150.0, 1000.0), 0.75)
        self.assertEqual(report.onset_cycles([], 1050.0, 1000.0), 0.0)


class InitialShearStiffness(unittest.TestCase):
    def test_linear_path_gives_its_slope_in_either_direction(self):
        import numpy as np
        gamma = np.linspace(0.0, 0.004, 9) + 0.01  # a stage that starts at gamma = 1 %
        tau = 2e3 + 5e7 * (gamma - 0.01)  # and tau = 2 kPa
        self.assertAlmostEqual(report.initial_shear_stiffness(
            {"strain_zx": gamma, "tau": tau}, 1.0), 5e7, delta=1.0)
        self.assertAlmostEqual(report.initial_shear_stiffness(
            {"strain_zx": 2 * 0.01 - gamma, "tau": 2 * 2e3 - tau}, -1.0), 5e7, delta=1.0)

    def test_short_stage_has_no_stiffness(self):
        self.assertIsNone(report.initial_shear_stiffness(
            {"strain_zx": [0.0, 0.0005], "tau": [0.0, 1.0]}, 1.0))


class SignChanges(unittest.TestCase):
    def test_linear_crossing(self):
        self.assertAlmostEqual(report.sign_changes([(-0.03, -1.0), (-0.01, 1.0)])[0], -0.02)

    def test_no_crossing(self):
        self.assertEqual(report.sign_changes([(0.0, 1.0), (0.01, 2.0)]), [])


class RecoveredAfterLiquefaction(unittest.TestCase):
    """The samples that carry |tau| >= tau_amp / 2 again after p' first fell below 0.05 p'0."""

    def rows(self, p):
        import numpy as np
        tau = np.array([0.0, 20.0, 25.0, 5.0, 0.0, -14.0, -13.0, 12.0])
        return {"tau": tau, "p": np.array(p, dtype=float)}

    def test_only_samples_after_the_liquefaction_count(self):
        p = [100, 80, 60, 3, 0.5, 30, 25, 30]  # below 5 (0.05 p0) first at sample 3
        liq = {"initial": 3, "reversals": [2, 6]}
        mask = report.phases(self.rows(p), 100.0, 25.0, liq)["recovered"]
        self.assertEqual(list(mask), [False] * 5 + [True, True, False])

    def test_without_liquefaction_there_is_no_recovery(self):
        liq = {"initial": None, "reversals": [2, 6]}
        mask = report.phases(self.rows([100] * 8), 100.0, 25.0, liq)["recovered"]
        self.assertFalse(mask.any())


class ShearAmplitude(unittest.TestCase):
    def test_reversals_at_the_strain_cap_are_left_out(self):
        import numpy as np
        import tables
        # Four reversals at tau = +-25 kPa, then eight at the +-6 % cap with tau near 0.
        gamma = [0.0, 0.001, -0.001, 0.001, -0.001] + [0.06 * (-1) ** k for k in range(8)] + [0.0]
        tau = [0.0, 25.0e3, -25.2e3, 24.9e3, -25.1e3] + [3.0e3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] + [0.0]
        rows = {"strain_zx": np.array(gamma), "tau": np.array(tau)}
        self.assertAlmostEqual(tables.shear_amplitude(rows), 25.05e3, delta=1.0)


class LastZeroStressRange(unittest.TestCase):
    def test_the_last_range_before_the_final_unloading(self):
        strain = np.array([0.0, 0.01, 0.02, 0.03, 0.02, 0.0, -0.01, -0.03, -0.05, -0.051])
        zero = np.array([False, True, True, False, True, True, True, False, False, True])
        self.assertEqual(report.last_zero_stress_range(strain, zero), (0.02, -0.01))

    def test_no_range(self):
        self.assertIsNone(report.last_zero_stress_range(np.zeros(4),
                                                        np.array([False, False, True, True])))


class DashpotShare(unittest.TestCase):
    def test_shares_are_ratios_of_sums_over_the_phase(self):
        rows = {"tau": np.array([10.0, -20.0, 30.0, 1.0]), "p": np.array([100.0, 100.0, 50.0, 1.0]),
                "tau_viscous": np.array([1.0, 3.0, -6.0, 1.0]),
                "p_viscous": np.array([10.0, -5.0, 5.0, 1.0])}
        mask = np.array([True, True, True, False])
        tau_share, p_share = report.dashpot_share(rows, mask)
        self.assertAlmostEqual(tau_share, 10.0 / 60.0, places=12)
        self.assertAlmostEqual(p_share, 20.0 / 250.0, places=12)
        self.assertEqual(report.share_text((tau_share, p_share)), "16.7 % / 8.0 %")

    def test_no_share_without_the_columns_or_samples(self):
        rows = {"tau": np.ones(3), "p": np.ones(3)}
        self.assertIsNone(report.dashpot_share(rows, np.ones(3, dtype=bool)))
        rows.update(tau_viscous=np.ones(3), p_viscous=np.ones(3))
        self.assertIsNone(report.dashpot_share(rows, np.zeros(3, dtype=bool)))
        self.assertTrue(report.share_text(None).startswith("–"))


class EndWords(unittest.TestCase):
    def test_each_end_is_named_with_its_setting(self):
        self.assertIn("count of cycles", report.end_words({}))
        self.assertIn("-3.6 %", report.end_words({"end": "residual_strain",
                                                  "end_strain_target": -0.036}))
        self.assertIn("cyclic.max_cycles", report.end_words({"end": "max_cycles",
                                                             "end_strain_target": -0.036}))


class FindingsEngine(unittest.TestCase):
    def test_names_the_engine_of_the_opening_paragraph_only(self):
        text = ("Written by hand against the run of engine `7f76fe3412ad` (seed 1).\n\n"
                "Later the engine `56a3b5558aae` is mentioned.")
        self.assertEqual(report.findings_engine(text), "7f76fe3412ad")
        self.assertIsNone(report.findings_engine("No engine here.\n\nengine `abcdef0`"))


class AbsoluteClosure(unittest.TestCase):
    class Rows:
        def __init__(self, **columns):
            self.columns = ["stage", "segment"] + list(columns)
            self.data = {k: np.asarray(v, dtype=float) for k, v in columns.items()}

        def __getitem__(self, column):
            return self.data[column]

    def rows(self, **over):
        base = dict(kinetic_energy=[1.0, 0.5, 0.25], strain_energy=[2.0, 2.5, 3.0],
                    boundary_work=[0.0, 1.0, 2.0], slip_heat=[0.0, 0.25, 0.5],
                    rolling_heat=[0.0, 0.0, 0.125], damping_heat=[0.0, 0.0, 0.5])
        base.update(over)
        return self.Rows(**base)

    def test_is_the_balance_between_the_first_and_last_sample_of_the_mask(self):
        # Delta E = 0.25, heat 1.125, work 2: 0.25 + 1.125 - 2 = -0.625 J
        rows = self.rows()
        self.assertAlmostEqual(report.absolute_closure(rows, np.array([True] * 3)), -0.625)
        # the first two samples only: 0 + 0.25 - 1
        self.assertAlmostEqual(
            report.absolute_closure(rows, np.array([True, True, False])), -0.75)

    def test_needs_the_columns_and_two_samples(self):
        rows = self.rows()
        del rows.data["damping_heat"]
        rows.columns.remove("damping_heat")
        self.assertIsNone(report.absolute_closure(rows, np.array([True] * 3)))
        self.assertIsNone(report.absolute_closure(self.rows(), np.array([True, False, False])))


if __name__ == "__main__":
    unittest.main()
