"""Unit tests of analysis/onset_rate_check.py: N_L of a stage stopped at initial liquefaction,
and each rate paired by seed with its half (run by CTest with Debian's python3)."""
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "analysis"))
import onset_rate_check as orc  # noqa: E402


class OnsetCycles(unittest.TestCase):
    def test_the_share_of_the_current_half_cycle_is_read_against_the_previous(self):
        # two reversals: one cycle; 100 of the previous half-cycle's 200 steps: a quarter more
        self.assertAlmostEqual(orc.onset_cycles([100, 300], 400), 1.25)
        # the first half-cycle runs from step 0
        self.assertAlmostEqual(orc.onset_cycles([100], 150), 0.75)

    def test_a_half_cycle_longer_than_the_previous_counts_half_a_cycle_at_most(self):
        self.assertAlmostEqual(orc.onset_cycles([100, 300], 900), 1.5)

    def test_before_the_first_reversal_it_is_zero(self):
        self.assertEqual(orc.onset_cycles([], 50), 0.0)


def run(seed, rate, n_l):
    return {"seed": seed, "strain_rate_per_s": rate, "N_L": n_l}


class RatePairs(unittest.TestCase):
    def test_each_rate_meets_its_half_over_the_seeds_run_at_both(self):
        runs = {2.5: {s: run(s, 2.5, 8.0 + s) for s in (1, 2, 3, 4)},
                1.25: {s: run(s, 1.25, 7.8 + s) for s in (1, 2, 3, 4)},
                0.625: {s: run(s, 0.625, 7.7 + s) for s in (1, 2, 3)}}
        rows = orc.check_rows(runs)
        self.assertEqual([(r["rate"], r["half_rate"]) for r in rows], [(2.5, 1.25), (1.25, 0.625)])
        first, second = rows
        self.assertEqual(first["n_seeds"], 4)
        self.assertAlmostEqual(first["median_diff"], -0.2)
        self.assertEqual(first["tolerance"], 0.5)
        self.assertEqual(first["verdict"], "passes")
        self.assertEqual(second["n_seeds"], 3)  # seed 4 has no run at 0.625 1/s

    def test_a_shift_past_the_tolerance_fails(self):
        runs = {2.0: {s: run(s, 2.0, 8.0 + s) for s in (1, 2, 3, 4)},
                1.0: {s: run(s, 1.0, 7.0 + s + 0.01 * s) for s in (1, 2, 3, 4)}}
        self.assertEqual(orc.check_rows(runs)[0]["verdict"], "fails")

    def test_a_rate_without_its_half_has_no_row(self):
        self.assertEqual(orc.check_rows({2.5: {1: run(1, 2.5, 8.0)}}), [])

    def test_a_folder_without_runs_is_refused(self):
        with self.assertRaisesRegex(orc.OnsetError, "no finished"):
            orc.read_sweep(HERE, "build/bin")


if __name__ == "__main__":
    unittest.main()
