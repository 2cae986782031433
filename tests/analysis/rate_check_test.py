"""Unit tests of analysis/rate_check.py's monotonic curve error (run by CTest with Debian's
python3)."""
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "analysis"))
import rate_check  # noqa: E402


def curve(gamma, tau, p):
    return {"strain_zx": np.asarray(gamma), "tau": np.asarray(tau), "p": np.asarray(p)}


class CurveError(unittest.TestCase):
    def test_the_same_curve_has_no_error(self):
        g = np.linspace(0.0, 0.1, 50)
        a = curve(g, 1e4 * g, 1e5 - 1e5 * g)
        e = rate_check.curve_error(a, a)
        self.assertEqual((e["tau"], e["p"], e["error"]), (0.0, 0.0, 0.0))

    def test_offsets_over_the_reference_peak_tau(self):
        # tau peaks at 10 kPa; the other curve is 1 kPa higher in tau and 3 kPa lower in p'.
        g = np.linspace(0.0, 0.1, 50)
        a = curve(g, 1e5 * g, np.full(50, 1e5))
        b = curve(g, 1e5 * g + 1e3, np.full(50, 0.97e5))
        e = rate_check.curve_error(a, b)
        self.assertAlmostEqual(e["tau"], 0.1, places=12)
        self.assertAlmostEqual(e["p"], 0.3, places=12)
        self.assertAlmostEqual(e["error"], 0.3, places=12)

    def test_compared_over_the_range_both_cover_from_their_own_start(self):
        # A negative shear that starts at gamma = 1 % and stops at 4 % of travel, against a
        # positive one to 10 %: compared on 0-4 % of travel, where they agree.
        g = np.linspace(0.0, 0.1, 101)
        a = curve(g, 1e5 * g, np.full(101, 1e5))
        travel = np.linspace(0.0, 0.04, 41)
        b = curve(0.01 - travel, 1e5 * travel, np.full(41, 1e5))
        e = rate_check.curve_error(a, b)
        self.assertAlmostEqual(e["strain"], 0.04, places=12)
        self.assertLess(e["error"], 1e-12)


if __name__ == "__main__":
    unittest.main()
