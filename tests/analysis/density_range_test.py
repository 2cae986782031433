"""analysis/density_range.py: the relative density and the table of the density range."""
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "analysis"))
import density_range  # noqa: E402
import report  # noqa: E402


class DensityRange(unittest.TestCase):
    def test_relative_density_is_one_at_e_min_and_zero_at_e_max(self):
        self.assertEqual(density_range.relative_density(0.6, 0.9, 0.6), 1.0)
        self.assertEqual(density_range.relative_density(0.9, 0.9, 0.6), 0.0)
        # Toyoura (Verdugo & Ishihara 1996) at the paper's e0: (0.977 - 0.743) / 0.38 = 61.6 %.
        self.assertAlmostEqual(density_range.relative_density(0.743, 0.977, 0.597),
                               0.234 / 0.38, places=12)

    def test_the_table_gives_the_means_and_the_void_ratio_of_the_paper_s_d_r(self):
        rows = [{"seed": 1, "e_max": 0.86, "e_min": 0.60}, {"seed": 2, "e_max": 0.88, "e_min": 0.62}]
        text = density_range.markdown(rows, [0.743], "abc")
        self.assertIn("| 1 | 0.8600 | 0.6000 |", text)
        self.assertIn("e_max 0.8700, e_min 0.6100", text)
        # D_r of 0.743 here: (0.87 - 0.743) / 0.26 = 48.8 %; Toyoura's 61.6 %.
        self.assertIn("| 0.7430 | 49 % | 62 % |", text)
        # The paper's D_r (61.6 %) in this range: 0.87 - 0.6158 x 0.26 = 0.710.
        self.assertIn("e = 0.710", text)

    def test_the_report_row_gives_e0_in_the_measured_range_beside_the_papers(self):
        with tempfile.TemporaryDirectory() as scratch:
            path = os.path.join(scratch, "density-range.csv")
            with open(path, "w", encoding="utf-8") as f:
                f.write("seed,e_max,e_min\n1,0.86,0.60\n2,0.88,0.62\n")
            label, ours, paper = report.density_range_row(path, 0.74)
        # (0.87 - 0.74) / 0.26 = 50 %; Toyoura at 0.743: 62 %.
        self.assertEqual(ours, "50 % (e_max 0.870, e_min 0.610, 2 seeds)")
        self.assertTrue(paper.startswith("62 %"))
        self.assertIn("density-range", label)
        self.assertTrue(report.density_range_row(None, 0.74)[1].startswith("–"))


if __name__ == "__main__":
    unittest.main()
