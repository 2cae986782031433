"""Unit tests of analysis/stage_rates.py: the checkpoints each stage kind's row reads are the
ones experiments/studies/stage-rates.json writes, and the half-rate error and floor against
the reference shear (run by CTest with Debian's python3)."""
import json
import os
import sys
import unittest

import numpy as np

SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(SOURCE, "analysis"))
import rate_check  # noqa: E402
import stage_rates  # noqa: E402


def shear(p_offset):
    # tau rises to 50 kPa over 5 %; p' falls from 100 kPa, shifted by p_offset (Pa).
    g = np.linspace(0.0, -0.05, 201)
    return {"strain_zx": g, "tau": 1e6 * g, "p": 1e5 + 4e5 * g + p_offset}


class StageRates(unittest.TestCase):
    def test_every_checkpoint_a_row_reads_is_a_point_of_the_study(self):
        with open(os.path.join(SOURCE, "experiments", "studies", "stage-rates.json"),
                  encoding="utf-8") as f:
            raw = json.load(f)
        points = {p["name"]: p for p in raw["points"]}
        self.assertEqual(os.path.join(*raw["folder"].split("/")), stage_rates.FOLDER)
        for kind in stage_rates.KINDS:
            names = stage_rates.study_checkpoints(kind)
            with self.subTest(kind=kind["kind"]):
                self.assertEqual(set(names.values()) - set(points), set())
                # The reference shear starts from the run folder's own stage checkpoint, each
                # variant's from the variant's state, in the same direction.
                reference = points[names["shear"]]
                self.assertIn(reference["from"], (kind["stage"], "recon_" + kind["stage"]))
                for v in stage_rates.VARIANTS:
                    self.assertEqual(points[names["shear_" + v]]["stage"], reference["stage"])
                    self.assertTrue(points[names["shear_" + v]]["from"].startswith("@"))
                half = points[names["stage_half_rate"]]
                self.assertEqual(half["scale"], {kind["knob"]: 0.5})
                self.assertEqual(points[names["stage_replica"]]["scale"],
                                 {"numerics.dt_factor": 1.05})
        # The branch adds the reconsolidations of its variants, and its quarter-rate chain.
        self.assertEqual(len(points), 3 * 5 + 2 + 3)
        self.assertEqual(points["b_quarter_rate"]["scale"], {"cyclic.strain_rate": 0.25})

    def test_the_half_rate_error_and_the_floor_against_the_reference(self):
        # Peak |tau| 50 kPa: p' offsets of 1.5 and 0.1 kPa are an error of 0.03 and a floor of
        # 0.002; the half-rate step is then converged by the 3 % line, not by the floor.
        error, floor = stage_rates.error_pair(shear(0.0), shear(1.5e3), shear(0.1e3))
        self.assertAlmostEqual(error, 0.03, places=12)
        self.assertAlmostEqual(floor, 0.002, places=12)
        self.assertTrue(rate_check.monotonic_converged(error, floor))
        error, floor = stage_rates.error_pair(shear(0.0), shear(5e3), shear(0.1e3))
        self.assertAlmostEqual(error, 0.1, places=12)
        self.assertFalse(rate_check.monotonic_converged(error, floor))

    def test_the_table_marks_the_verdict_and_the_branchs_own_path(self):
        row = {"kind": "branch shear", "knob": "cyclic.strain_rate", "judged_by": "monotonic −5 %",
               "shear_error": 0.03, "shear_floor": 0.002, "converged": True,
               "path_error": 0.5, "path_floor": 0.4, "shear_error_quarter": 0.02,
               "path_error_quarter": 0.3, "steps": 1000, "stage_s": 2.0,
               "steps_half_rate": 2000, "stage_s_half_rate": 4.0}
        text = stage_rates.markdown([row], "paper")
        self.assertIn("| branch shear | `cyclic.strain_rate` | monotonic −5 % | 0.030 | 0.002 | "
                      "yes | 0.020 | 0.500, 0.400 (0.300) | 1,000 (2) | 2,000 (4) |", text)


if __name__ == "__main__":
    unittest.main()
