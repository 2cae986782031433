"""Unit tests of analysis/ensemble.py's pure functions (run by CTest with Debian's python3)."""
import json
import math
import os
import sys
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "analysis"))
import ensemble  # noqa: E402

PAPER_VALUES = os.path.join(HERE, "..", "..", "experiments", "reference", "paper-values.json")


class SeedOfFolder(unittest.TestCase):
    def test_the_seed_is_the_folder_names_suffix(self):
        self.assertEqual(ensemble.seed_of("runs/paper-seed12"), 12)
        self.assertEqual(ensemble.seed_of("runs/paper-lab-void-ratio-seed3/"), 3)

    def test_a_folder_without_a_seed_is_refused(self):
        with self.assertRaisesRegex(ensemble.EnsembleError, "not a seed's run folder"):
            ensemble.seed_of("runs/paper")


class MedianCI(unittest.TestCase):
    def test_fewer_than_three_values_give_no_ci_and_say_so(self):
        low, high, note = ensemble.median_ci([0.5, 0.7])
        self.assertIsNone(low)
        self.assertIsNone(high)
        self.assertEqual(note, "n = 2 < 3: no CI")
        # None and NaN do not count as values
        self.assertEqual(ensemble.median_ci([0.5, None, math.nan, 0.7])[2], "n = 2 < 3: no CI")

    def test_equal_values_give_the_value_as_ci(self):
        self.assertEqual(ensemble.median_ci([2.0, 2.0, 2.0, 2.0]),
                         (2.0, 2.0, "all 4 values equal: the CI is the value"))

    def test_the_ci_brackets_the_median_and_is_reproducible(self):
        values = [8.55, 11.0, 12.0, 13.5, 10.0, 9.2, 10.7, 12.4]
        low, high, note = ensemble.median_ci(values)
        self.assertEqual(note, "")
        self.assertLessEqual(low, float(np.median(values)))
        self.assertGreaterEqual(high, float(np.median(values)))
        self.assertGreaterEqual(low, min(values))
        self.assertLessEqual(high, max(values))
        self.assertLess(low, high)
        self.assertEqual((low, high, note), ensemble.median_ci(values))

    def test_a_wider_spread_gives_a_wider_ci(self):
        narrow = ensemble.median_ci([10.0, 10.1, 9.9, 10.05, 9.95, 10.02])
        wide = ensemble.median_ci([10.0, 12.0, 8.0, 11.0, 9.0, 10.5])
        self.assertLess(narrow[1] - narrow[0], wide[1] - wide[0])


class PaperIntervals(unittest.TestCase):
    def test_points_ranges_and_signs(self):
        self.assertEqual(ensemble.paper_interval({"value": -0.051}), (-0.051, -0.051))
        self.assertEqual(ensemble.paper_interval({"value": 10, "tolerance": 1}), (9.0, 11.0))
        self.assertEqual(ensemble.paper_interval({"low": 0.45, "high": 0.6}), (0.45, 0.6))
        self.assertEqual(ensemble.paper_interval({"high": 0.0}), (None, 0.0))
        self.assertIsNone(ensemble.paper_interval({"value": None, "words": "not given"}))
        self.assertIsNone(ensemble.paper_interval(None))

    def test_the_papers_value_as_text(self):
        self.assertEqual(ensemble.paper_text({"low": 0.45, "high": 0.6}), "0.45–0.6")
        self.assertEqual(ensemble.paper_text({"value": 0.45, "tolerance": 0.025}), "0.45 ± 0.025")
        self.assertEqual(ensemble.paper_text({"high": 0.0}), "< 0")
        self.assertEqual(ensemble.paper_text({"low": 0.0}), "> 0")
        self.assertEqual(ensemble.paper_text({"value": None}), "")

    def test_overlap_and_within(self):
        self.assertTrue(ensemble.agrees((0.40, 0.47), (0.45, 0.60)))
        self.assertFalse(ensemble.agrees((0.30, 0.44), (0.45, 0.60)))
        self.assertTrue(ensemble.agrees((-0.06, -0.04), (-0.051, -0.051)))
        self.assertFalse(ensemble.agrees((-0.04, -0.03), (-0.051, -0.051)))
        # a claim of sign holds only where the whole CI is on its side
        self.assertTrue(ensemble.agrees((-0.9, -0.1), (None, 0.0), "within"))
        self.assertFalse(ensemble.agrees((-0.9, 0.1), (None, 0.0), "within"))
        self.assertTrue(ensemble.agrees((-0.9, 0.1), (None, 0.0), "overlap"))


class Verdicts(unittest.TestCase):
    values = [0.50, 0.52, 0.55, 0.49, 0.51]

    def test_a_calibrated_metric_is_never_scored(self):
        entry = {"value": 10, "tolerance": 1}
        self.assertEqual(ensemble.verdict("calibrated", [10, 10, 10], (10, 10), "", entry),
                         "calibrated")

    def test_predicted_metrics_agree_or_disagree_by_the_ci(self):
        ci = (0.49, 0.55)
        self.assertEqual(ensemble.verdict("predicted", self.values, ci, "",
                                          {"low": 0.45, "high": 0.6}), "agreement")
        self.assertEqual(ensemble.verdict("predicted", self.values, ci, "",
                                          {"low": 0.75, "high": 0.8}), "disagreement")

    def test_no_paper_value_no_seed_too_few_seeds(self):
        self.assertEqual(ensemble.verdict("predicted", self.values, (0.49, 0.55), "",
                                          {"value": None}), "no paper value")
        self.assertEqual(ensemble.verdict("predicted", [], (None, None), "n = 0 < 3: no CI",
                                          {"value": 1.0}), "no seed has it")
        self.assertEqual(ensemble.verdict("predicted", [1.0, 2.0], (None, None),
                                          "n = 2 < 3: no CI", {"value": 1.0}),
                         "n = 2 < 3: no CI")

    def test_equal_values_say_so_beside_the_verdict(self):
        note = "all 3 values equal: the CI is the value"
        self.assertEqual(ensemble.verdict("predicted", [2.9] * 3, (2.9, 2.9), note,
                                          {"low": 2.8, "high": 2.9}), note + ": agreement")


class SummaryRows(unittest.TestCase):
    def rows(self):
        base = {c: None for c in ensemble.SEED_COLUMNS}
        out = []
        for seed, (cycles, ps, a_a) in enumerate([(10, 0.5, -0.8), (11, 0.52, -0.6),
                                                  (9, 0.55, -1.0), (10, 0.49, -0.7)], 1):
            out.append({**base, "seed": seed, "engine": "abc", "cycles_to_a": cycles,
                        "Ps_zero": ps, "A_a": a_a})
        return out

    def test_one_row_per_numeric_column_with_kinds_from_the_calibrated_list(self):
        with open(PAPER_VALUES, encoding="utf-8") as f:
            paper = json.load(f)
        summary = ensemble.summary_rows(self.rows(), paper, ["cycles_to_a"])
        metrics = [r["metric"] for r in summary]
        self.assertEqual(metrics, [c for c in ensemble.SEED_COLUMNS
                                   if c not in ensemble.TEXT_COLUMNS])
        by = {r["metric"]: r for r in summary}
        self.assertEqual(by["cycles_to_a"]["kind"], "calibrated")
        self.assertEqual(by["cycles_to_a"]["verdict"], "calibrated")
        self.assertEqual(by["cycles_to_a"]["n"], 4)
        self.assertEqual(by["cycles_to_a"]["median"], 10.0)
        self.assertEqual(by["Ps_zero"]["kind"], "predicted")
        self.assertEqual(by["Ps_zero"]["verdict"], "agreement")
        self.assertEqual(by["Ps_zero"]["paper"], "0.45–0.6")
        self.assertIn("P_s ranged from 45% to 60%", by["Ps_zero"]["paper_source"])
        self.assertEqual(by["A_a"]["verdict"], "agreement")  # every seed < 0
        self.assertEqual(by["N_L"]["n"], 0)
        self.assertEqual(by["N_L"]["verdict"], "no paper value")
        self.assertEqual(by["a_strain"]["verdict"], "no seed has it")

    def test_A_at_1_and_3_percent_is_held_against_the_papers_A(self):
        with open(PAPER_VALUES, encoding="utf-8") as f:
            paper = json.load(f)
        rows = self.rows()
        for row, value in zip(rows, (0.2, 0.1, 0.3, 0.15)):
            row["A_a_1pct"] = value  # every seed > 0: against the paper's A_a < 0
            row["A_sign_change_strain_3pct"] = -0.02
        by = {r["metric"]: r for r in ensemble.summary_rows(rows, paper, [])}
        self.assertEqual(by["A_a_1pct"]["paper"], "< 0")
        self.assertEqual(by["A_a_1pct"]["verdict"], "disagreement")
        self.assertEqual(by["A_sign_change_strain_3pct"]["paper"], "-0.02")
        self.assertIn("agreement", by["A_sign_change_strain_3pct"]["verdict"])
        self.assertEqual(by["recon_strain_a"]["verdict"], "no paper value")

    def test_the_shipped_paper_values_name_only_known_metrics(self):
        with open(PAPER_VALUES, encoding="utf-8") as f:
            paper = json.load(f)
        known = set(ensemble.SEED_COLUMNS) - ensemble.TEXT_COLUMNS
        self.assertLessEqual(set(paper["metrics"]), known)
        self.assertLessEqual(set(paper["calibrated"]), known)
        self.assertIn("cycles_to_a", paper["calibrated"])
        for metric, entry in paper["metrics"].items():
            self.assertTrue(entry.get("words"), metric)
            self.assertTrue(entry.get("where"), metric)


class ReversalsAfterTheOnset(unittest.TestCase):
    def cyclic(self, initial):
        strain = np.array([0.0, 0.004, 0.0, -0.004, 0.01, 0.03, -0.02, -0.05, 0.06, -0.07])
        return {"rows": {"strain_zx": strain},
                "liquefaction": {"initial": initial, "reversals": [1, 3, 5, 7, 8]}}

    def test_the_first_three_reversals_from_the_onsets_half_cycle_on(self):
        self.assertEqual(ensemble.reversal_strains_after_onset(self.cyclic(4)),
                         [0.03, -0.05, 0.06])
        self.assertEqual(ensemble.reversal_strains_after_onset(self.cyclic(8)), [0.06])

    def test_none_without_liquefaction(self):
        self.assertEqual(ensemble.reversal_strains_after_onset(self.cyclic(None)), [])


class Band(unittest.TestCase):
    def test_the_band_spans_the_curves_bin_by_bin(self):
        x = np.linspace(0.0, 1.0, 101)
        curves = [(x, x), (x, x + 1.0), (x[:50], x[:50] + 0.5)]
        centres, median, low, high, count = ensemble.band(curves, bins=10)
        self.assertEqual(len(centres), 10)
        np.testing.assert_allclose(high - low, 1.0, atol=1e-12)
        # the third curve covers only the first half of the range
        self.assertEqual(list(count), [3] * 5 + [2] * 5)
        np.testing.assert_allclose(median[:5], low[:5] + 0.5, atol=1e-12)

    def test_no_curves_give_an_empty_band(self):
        centres, median, low, high, count = ensemble.band([])
        self.assertEqual(len(centres), 0)


if __name__ == "__main__":
    unittest.main()
