"""Unit tests of analysis/seed_in_ensemble.py: a seed's value, rank and the ensemble's median
[CI] in the report's section (run by CTest with Debian's python3)."""
import csv
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "analysis"))
import seed_in_ensemble as sie  # noqa: E402

SEED_HEADER = ["seed", "engine", "e0", "N_L", "a_strain", "A_c"]
SUMMARY_HEADER = ["metric", "n", "median", "ci_low", "ci_high"]


def write_csv(path, header, rows):
    with open(path, "w", encoding="utf-8", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


class SeedInEnsemble(unittest.TestCase):
    def setUp(self):
        self.scratch = tempfile.TemporaryDirectory(prefix="seed_in_ensemble_test_")
        self.folder = self.scratch.name
        write_csv(os.path.join(self.folder, "seeds.csv"), SEED_HEADER, [
            [1, "eng1", 0.709, 7.76, -0.049, -0.19],
            [2, "eng1", 0.708, 8.15, -0.069, -0.05],
            [3, "eng1", 0.710, 8.09, -0.039, -0.47],
            [4, "eng1", 0.709, 10.63, "", -0.28]])
        write_csv(os.path.join(self.folder, "summary.csv"), SUMMARY_HEADER, [
            ["N_L", 4, 8.12, 7.76, 10.63], ["a_strain", 3, -0.049, -0.069, -0.039]])

    def tearDown(self):
        self.scratch.cleanup()

    def row(self, rows, metric):
        return next(r for r in rows if r[0] == metric)

    def test_rank_counts_the_seeds_below_and_ties_share_the_lower_rank(self):
        self.assertEqual(sie.rank(7.76, [7.76, 8.15, 8.09, 10.63]), (1, 4))
        self.assertEqual(sie.rank(10.63, [7.76, 8.15, 8.09, 10.63]), (4, 4))
        self.assertEqual(sie.rank(0.709, [0.709, 0.708, 0.710, 0.709]), (2, 4))

    def test_a_seeds_values_ranks_and_the_ensembles_interval(self):
        seeds = sie.read_rows(os.path.join(self.folder, "seeds.csv"))
        summary = sie.read_rows(os.path.join(self.folder, "summary.csv"))
        rows, own = sie.rows_for(1, seeds, summary)
        self.assertEqual(own["engine"], "eng1")
        metric, _, value, place, median, low, high, _ = self.row(rows, "N_L")
        self.assertAlmostEqual(value, 7.76)
        self.assertEqual(place, (1, 4))
        self.assertEqual((median, low, high), (8.12, 7.76, 10.63))
        # a seed without the metric is left out of the count, not ranked as zero
        _, _, value, place, *_ = self.row(rows, "a_strain")
        self.assertEqual(place, (2, 3))
        # a metric the summary lacks has no interval, and one neither file has no value
        _, _, value, place, median, *_ = self.row(rows, "A_c")
        self.assertEqual((place, median), ((3, 4), None))
        _, _, value, place, *_ = self.row(rows, "Z_recovery")
        self.assertEqual((value, place), (None, None))

    def test_the_section_names_the_seed_and_flags_another_engine(self):
        lines = sie.section(self.folder, 1, ["eng1"])
        text = "\n".join(lines)
        self.assertIn("seed 1 of the ensemble", text)
        self.assertIn("| cycles to initial liquefaction (`N_L`) | 7.76 | 1 of 4 | 8.12 [7.76, 10.63] |",
                      text)
        self.assertIn("| residual strain of [a] (`a_strain`) | -4.90 % | 2 of 3 |", text)
        self.assertNotIn("Not this run's engine", text)
        other = "\n".join(sie.section(self.folder, 1, ["eng2"]))
        self.assertIn("Not this run's engine", other)

    def test_a_seed_outside_the_ensemble_or_a_missing_folder_is_a_clear_error(self):
        with self.assertRaisesRegex(sie.SeedInEnsembleError, "seed 9 is not in"):
            sie.section(self.folder, 9, [])
        with self.assertRaisesRegex(sie.SeedInEnsembleError, "no such file"):
            sie.section(os.path.join(self.folder, "absent"), 1, [])

    def test_the_seed_comes_from_the_experiments_name(self):
        self.assertEqual(sie.seed_of_experiment("paper-ensemble-seed1"), 1)
        self.assertEqual(sie.seed_of_experiment("paper-ensemble-seed12"), 12)
        self.assertIsNone(sie.seed_of_experiment("paper"))


if __name__ == "__main__":
    unittest.main()
