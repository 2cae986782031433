"""Unit tests of analysis/rate_ladder.py: the runs a ladder needs, each rate's error against the
next slower one and the verdict against the chaos floor (run by CTest with Debian's python3)."""
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "analysis"))
import rate_ladder  # noqa: E402


def curve(p_offset):
    # tau rises to 40 kPa over 5 %; p' falls from 100 kPa, shifted by p_offset (Pa).
    g = np.linspace(0.0, 0.05, 101)
    return {"strain_zx": g, "tau": 8e5 * g, "p": 1e5 - 6e5 * g + p_offset,
            "inertial_number": np.full(101, 1e-4)}


class RateLadder(unittest.TestCase):
    def test_one_run_per_rate_and_a_replica_of_the_fastest(self):
        runs = rate_ladder.run_names([10.0, 2.5])
        self.assertEqual(runs, [("mono_10", 10.0), ("mono_2p5", 2.5),
                                ("mono_10_replica", "replica")])

    def test_each_rate_against_the_next_slower_and_the_floor(self):
        # Peak tau 40 kPa: p' offsets of 8 and 2 kPa between neighbours are errors of 0.2 and
        # 0.05; the replica differs by 0.4 kPa, a floor of 0.01.
        rates = [10.0, 5.0, 2.0]
        curves = {10.0: curve(10e3), 5.0: curve(2e3), 2.0: curve(0.0), "replica": curve(10.4e3)}
        costs = {r: {"steps": 100, "wall_s": 1.0} for r in rates + ["replica"]}
        rows = rate_ladder.ladder_rows(rates, curves, costs)
        self.assertAlmostEqual(rows[0]["error_vs_slower"], 0.2, places=12)
        self.assertAlmostEqual(rows[1]["error_vs_slower"], 0.05, places=12)
        self.assertIsNone(rows[2]["error_vs_slower"])
        self.assertAlmostEqual(rows[0]["floor"], 0.01, places=12)
        self.assertEqual([r["within_floor"] for r in rows], [False, False, None])
        self.assertIn("No rate of the ladder is within the floor",
                      rate_ladder.markdown(rows, 0.05, "consolidated.h5"))
        curves[5.0] = curve(0.2e3)  # 5 against 2 1/s: 0.005, within the floor
        rows = rate_ladder.ladder_rows(rates, curves, costs)
        self.assertEqual([r["within_floor"] for r in rows], [False, True, None])
        self.assertIn("The fastest rate within the floor: 5 1/s.",
                      rate_ladder.markdown(rows, 0.05, "consolidated.h5"))

    def test_a_run_to_another_strain_is_named(self):
        rows = [{"rate_per_s": 10.0, "strain_end": 0.05}, {"rate_per_s": 5.0, "strain_end": 0.1},
                {"rate_per_s": 2.0, "strain_end": 0.0499}]
        self.assertEqual(rate_ladder.other_strains(rows, 0.05), [5.0])
        self.assertEqual(rate_ladder.other_strains(rows[:1], 0.05), [])


if __name__ == "__main__":
    unittest.main()
