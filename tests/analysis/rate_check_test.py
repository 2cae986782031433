"""Unit tests of analysis/rate_check.py: the monotonic curve error, and the cyclic stage's
outcome and half-rate verdicts that the fidelity criteria read (run by CTest with Debian's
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


def cyclic_series(knots, samples=20):
    """Rows of a cyclic series through (strain, tau, p') knots, linear in between, with the
    microstructure columns: Z = 3 and P_s = 0.4, P_r = 0.8 where |tau| >= 12.5 kPa, else
    Z = 1, P_s = 0.6, P_r = 1."""
    g, t, p = [], [], []
    for (g0, t0, p0), (g1, t1, p1) in zip(knots, knots[1:]):
        f = np.linspace(0.0, 1.0, samples, endpoint=False)
        g += list(g0 + f * (g1 - g0))
        t += list(t0 + f * (t1 - t0))
        p += list(p0 + f * (p1 - p0))
    g.append(knots[-1][0]), t.append(knots[-1][1]), p.append(knots[-1][2])
    tau = np.asarray(t)
    strong = np.abs(tau) >= 12.5e3
    return {"strain_zx": np.asarray(g), "tau": tau, "p": np.asarray(p),
            "step": np.arange(len(g), dtype=float),
            "coordination": np.where(strong, 3.0, 1.0), "P_s": np.where(strong, 0.4, 0.6),
            "P_r": np.where(strong, 0.8, 1.0)}


# tau_amp 25 kPa, p'0 100 kPa: four half-cycles of small strain while p' falls, the onset
# (p' < 5 kPa) in the fifth, which regains tau_amp at +3 %; the sixth regains it at -5 %; the
# seventh ends at the +10 % cap with 2 kPa; then the unloading to tau = 0 at +9.8 %.
AMP = 25e3
KNOTS = [(0.0, 0.0, 1e5), (0.002, AMP, 9e4), (-0.002, -AMP, 7e4), (0.002, AMP, 5e4),
         (-0.003, -AMP, 3e4), (0.0, 0.0, 1e3), (0.03, AMP, 4e4), (0.0, 0.0, 1e3),
         (-0.05, -AMP, 4e4), (0.0, 0.0, 1e3), (0.10, 2e3, 3e3), (0.098, 0.0, 2e3)]


class CyclicOutcome(unittest.TestCase):
    def test_the_reversals_that_regained_the_amplitude_after_the_onset(self):
        x = rate_check.cyclic_outcome(cyclic_series(KNOTS), 1e5)
        self.assertEqual(len(x["reversals"]), 2)
        self.assertAlmostEqual(x["reversals"][0], 0.03, places=12)
        self.assertAlmostEqual(x["reversals"][1], -0.05, places=12)
        # The onset lies in the fifth half-cycle, between reversals 4 (2.0 cycles) and 5 (2.5).
        self.assertGreater(x["cycles_to_liquefaction"], 2.0)
        self.assertLess(x["cycles_to_liquefaction"], 2.5)
        self.assertAlmostEqual(x["residual_strain"], 0.098, places=12)

    def test_recovery_medians_read_only_the_samples_at_half_the_amplitude_after_the_onset(self):
        x = rate_check.cyclic_outcome(cyclic_series(KNOTS), 1e5)
        self.assertEqual((x["medians"]["Z"], x["medians"]["P_s"], x["medians"]["P_r"]),
                         (3.0, 0.4, 0.8))
        self.assertGreater(x["recovered_samples"], 0)

    def test_no_onset_no_reversals_and_no_medians(self):
        x = rate_check.cyclic_outcome(cyclic_series(KNOTS[:5]), 1e5)
        self.assertIsNone(x["cycles_to_liquefaction"])
        self.assertEqual(x["reversals"], [])
        self.assertIsNone(x["medians"]["Z"])


class HalfRateVerdicts(unittest.TestCase):
    @staticmethod
    def outcome(onset, reversals, z, ps, pr):
        return {"cycles_to_liquefaction": onset, "reversals": reversals,
                "medians": {"Z": z, "P_s": ps, "P_r": pr}}

    def test_each_line_at_its_tolerance(self):
        reference = self.outcome(5.0, [0.03, -0.05], 2.9, 0.45, 0.78)
        inside = self.outcome(4.0, [0.049, -0.069], 3.19, 0.549, 0.879)
        outside = self.outcome(3.9, [0.0501, -0.0701], 3.21, 0.551, 0.881)
        self.assertEqual([h for _, h, _ in rate_check.half_rate_verdicts(reference, inside)],
                         [True] * 6)
        self.assertEqual([h for _, h, _ in rate_check.half_rate_verdicts(reference, outside)],
                         [False] * 6)

    def test_what_a_run_lacks_is_not_judged(self):
        reference = self.outcome(5.0, [0.03], None, None, None)
        halved = self.outcome(None, [], 3.0, 0.4, 0.8)
        self.assertEqual([h for _, h, _ in rate_check.half_rate_verdicts(reference, halved)],
                         [None] * 6)


if __name__ == "__main__":
    unittest.main()
