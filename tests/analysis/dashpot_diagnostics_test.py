"""Unit tests of analysis/dashpot_diagnostics.py: the half-cycles the strain cap ended after
the onset and the dashpots' share of the stress before and after it (run by CTest with
Debian's python3)."""
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "analysis"))
sys.path.insert(0, os.path.dirname(__file__))
import dashpot_diagnostics  # noqa: E402
from rate_check_test import AMP, KNOTS, cyclic_series  # noqa: E402


class DashpotDiagnostics(unittest.TestCase):
    def test_the_cap_ended_one_half_cycle_after_the_onset(self):
        # KNOTS: after the onset two reversals regain tau_amp, the third ends at the +10 % cap
        # with 2 kPa.
        rows = cyclic_series(KNOTS)
        self.assertEqual(dashpot_diagnostics.capped_after_onset(rows, 1e5, AMP), 1)
        self.assertEqual(dashpot_diagnostics.capped_after_onset(cyclic_series(KNOTS[:5]), 1e5,
                                                                AMP), 0)

    def test_viscous_share_before_and_after_the_onset(self):
        # The dashpots carry 10 % of tau and 1 % of p' before the onset, 50 % and 20 % after.
        rows = cyclic_series(KNOTS)
        onset = int(np.nonzero(rows["p"] < 0.05e5)[0][0])
        factor_tau = np.where(np.arange(len(rows["p"])) < onset, 0.1, 0.5)
        factor_p = np.where(np.arange(len(rows["p"])) < onset, 0.01, 0.2)
        rows["tau_viscous"] = factor_tau * rows["tau"]
        rows["p_viscous"] = factor_p * rows["p"]
        before, after = dashpot_diagnostics.viscous_shares(rows, 1e5)
        self.assertAlmostEqual(before[0], 0.1, places=12)
        self.assertAlmostEqual(before[1], 0.01, places=12)
        self.assertAlmostEqual(after[0], 0.5, places=12)
        self.assertAlmostEqual(after[1], 0.2, places=12)


if __name__ == "__main__":
    unittest.main()
