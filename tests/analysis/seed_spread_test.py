"""Unit tests of analysis/seed_spread.py's helpers (run by CTest with Debian's python3)."""
import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "analysis"))
import seed_spread  # noqa: E402


class ValueAtZeroStrain(unittest.TestCase):
    def test_linear_between_the_states_that_bracket_zero(self):
        # [d] at -1 % with A = -0.08, [e] at +2.8 % with A = +0.34: 0 % lies 1/3.8 of the way.
        points = [(-0.03, -0.34), (0.028, 0.34), (-0.01, -0.08)]
        self.assertAlmostEqual(seed_spread.value_at_zero_strain(points),
                               -0.08 + 0.42 * 0.01 / 0.038, places=12)

    def test_none_when_every_state_lies_on_one_side(self):
        self.assertIsNone(seed_spread.value_at_zero_strain([(-0.03, -0.3), (-0.01, -0.1)]))
        self.assertIsNone(seed_spread.value_at_zero_strain([(-0.01, None), (0.02, 0.3)]))


class FindingsTable(unittest.TestCase):
    def test_one_row_per_quantity_with_the_range_over_the_seeds(self):
        columns = [("paper", [(2, "cycles", 3.53, ".2f"), (2, "gamma", -0.06, "pct")]),
                   ("paper-seed2", [(2, "cycles", 3.01, ".2f"), (2, "gamma", None, "pct")]),
                   ("paper-seed3", [(2, "cycles", 4.2, ".2f"), (2, "gamma", -0.051, "pct")])]
        lines = seed_spread.findings_table(columns)
        self.assertEqual(lines[0],
                         "| row | quantity | paper | paper-seed2 | paper-seed3 | range over the seeds |")
        self.assertEqual(lines[2], "| 2 | cycles | 3.53 | 3.01 | 4.20 | 3.01 … 4.20 |")
        # A seed without the value shows a dash and leaves the range to the others.
        self.assertEqual(lines[3], "| 2 | gamma | -6.00 % | – | -5.10 % | -6.00 % … -5.10 % |")
        self.assertEqual(len(lines), 4)

    def test_a_quantity_only_one_seed_has_gets_no_range(self):
        lines = seed_spread.findings_table([("s1", [(5, "A at [f]", 0.1, "+.3f")]),
                                            ("s2", [])])
        self.assertEqual(lines[2], "| 5 | A at [f] | +0.100 | – | – |")


if __name__ == "__main__":
    unittest.main()
