"""Unit tests of analysis/rate_ladder.py: the runs a ladder needs, each rate's error against the
next slower one and the verdict against the chaos floor (run by CTest with Debian's python3)."""
import os
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "analysis"))
import rate_ladder  # noqa: E402
import tables as tb  # noqa: E402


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

    def test_converged_at_three_percent_or_twice_the_floor(self):
        # Peak tau 40 kPa. Floor 0.01 (replica 0.4 kPa off). 10 against 5 1/s: 1.2 kPa, 0.03,
        # converged by the 3 % line though outside the floor; 5 against 2 1/s: 1.24 kPa, 0.031,
        # neither 3 % nor twice the floor.
        rates = [10.0, 5.0, 2.0]
        curves = {10.0: curve(2.44e3), 5.0: curve(1.24e3), 2.0: curve(0.0),
                  "replica": curve(2.84e3)}
        costs = {r: {"steps": 100, "wall_s": 1.0} for r in rates + ["replica"]}
        rows = rate_ladder.ladder_rows(rates, curves, costs)
        self.assertEqual([r["converged"] for r in rows], [True, False, None])
        self.assertIn("The fastest converged rate: 10 1/s.",
                      rate_ladder.markdown(rows, 0.05, "consolidated.h5"))
        # A floor of 0.02 (replica 0.8 kPa off): 0.031 is within twice of it.
        curves["replica"] = curve(3.24e3)
        rows = rate_ladder.ladder_rows(rates, curves, costs)
        self.assertEqual([r["converged"] for r in rows], [True, True, None])

    def test_each_start_and_direction_has_its_own_folder(self):
        self.assertEqual(tb.ladder_folder("consolidated"),
                         os.path.join("rate-check", "ladder-consolidated-pos"))
        self.assertEqual(tb.ladder_folder("recon_a", "neg"),
                         os.path.join("rate-check", "ladder-recon_a-neg"))
        self.assertEqual(tb.ladder_start_and_sense("rate-check/ladder-recon_a-neg"),
                         ("recon_a", "neg"))
        with tempfile.TemporaryDirectory() as run:
            for name in ("ladder-recon_a-neg", "ladder-consolidated-pos", "ladder-recon_a-pos",
                         "other"):
                os.makedirs(os.path.join(run, "rate-check", name))
            self.assertEqual(tb.ladder_folders(run), [
                os.path.join("rate-check", n) for n in
                ("ladder-consolidated-pos", "ladder-recon_a-neg", "ladder-recon_a-pos")])
        self.assertIn("after reconsolidation", rate_ladder.markdown(
            [{"rate_per_s": 10.0, "steps": 1, "stage_s": 1.0, "max_inertial_number": 1e-4,
              "p_end_kPa": 1.0, "tau_end_kPa": 1.0, "error_vs_slower": None, "floor": 0.01,
              "within_floor": None, "converged": None}], 0.05, "recon_a.h5"))

    def test_a_run_to_another_strain_is_named(self):
        rows = [{"rate_per_s": 10.0, "strain_end": 0.05}, {"rate_per_s": 5.0, "strain_end": 0.1},
                {"rate_per_s": 2.0, "strain_end": 0.0499}]
        self.assertEqual(rate_ladder.other_strains(rows, 0.05), [5.0])
        self.assertEqual(rate_ladder.other_strains(rows[:1], 0.05), [])


if __name__ == "__main__":
    unittest.main()
