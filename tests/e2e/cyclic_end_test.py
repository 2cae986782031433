#!/usr/bin/env python3
"""dem-cyclic's two ends of control 'stress' on the tiny experiment (200 grains, run by CTest
with Debian's python3):

  - cyclic.end 'cycles' (the default, the paper's protocol): tau = 0 after cyclic.cycles;
  - cyclic.end 'residual_strain': after initial liquefaction, the first tau = 0 after a
    reversal at -tau_amp where gamma_zx <= cyclic.end_strain, with |tau| there within 5 % of
    tau_amp; when that never comes, tau = 0 after cyclic.max_cycles, a warning on stderr and
    the summary's end 'max_cycles';
  - cyclic.liquefied_strain_rate: the boundary's rate from initial liquefaction on, and that
    of a branch shear from the state; set to cyclic.strain_rate it keeps every bit.

Usage: cyclic_end_test.py SOURCE_DIR BIN_DIR
"""
import csv
import json
import os
import sys
import tempfile
import unittest

import make_driver

SOURCE = BIN = None  # set from the command line


def run(*args):
    return make_driver.stage(BIN, *args)


def last_event(events):
    with open(events) as f:
        return json.loads(f.read().splitlines()[-1])


class CyclicEnd(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scratch = tempfile.TemporaryDirectory(prefix="cyclic_end_test_")
        cls.dir = cls.scratch.name
        cls.config = os.path.join(SOURCE, "experiments", "tiny.json")
        specimen = os.path.join(cls.dir, "specimen.h5")
        cls.consolidated = os.path.join(cls.dir, "consolidated.h5")
        run("dem-specimen", "--config", cls.config, "--out", specimen)
        run("dem-consolidate", "--config", cls.config, "--in", specimen, "--out",
            cls.consolidated)

    @classmethod
    def tearDownClass(cls):
        cls.scratch.cleanup()

    def cyclic(self, name, *settings):
        out = os.path.join(self.dir, name + ".h5")
        events = os.path.join(self.dir, name + ".jsonl")
        sets = []
        for s in settings:
            sets += ["--set", s]
        done = run("dem-cyclic", "--config", self.config, "--in", self.consolidated, "--out",
                   out, "--events", events, *sets)
        state = json.loads(run("dem-inspect", out, "--json").stdout)
        return last_event(events)["summary"], state, done.stderr

    def series(self, checkpoint, stage):
        path = checkpoint + ".csv"
        run("dem-series", checkpoint, "--csv", path)
        with open(path, newline="") as f:
            return [r for r in csv.DictReader(f) if r["stage"] == stage]

    def test_the_liquefied_rate_takes_over_at_initial_liquefaction(self):
        # tiny's cyclic.strain_rate is 20 1/s; CSR 0.45 liquefies it in its third cycle
        residual = ['cyclic.end="residual_strain"', "cyclic.end_strain=-0.004",
                    "cyclic.max_cycles=20", "cyclic.csr=0.45"]
        summary, _, _ = self.cyclic("liquefied_half", *residual, "cyclic.liquefied_strain_rate=10")
        switch = summary["liquefied_rate_step"]
        self.assertEqual(summary["liquefied_strain_rate"], 10)
        self.assertGreater(switch, 0)
        self.assertEqual(summary["end"], "residual_strain")
        rows = self.series(os.path.join(self.dir, "liquefied_half.h5"), "cyclic")
        # shear_rate is the walls' rate read back: within round-off of the imposed one
        before = {abs(float(r["shear_rate"])) for r in rows if int(r["step"]) < switch}
        after = {abs(float(r["shear_rate"])) for r in rows if int(r["step"]) >= switch}
        self.assertTrue(before and after)
        for rate in before:
            self.assertAlmostEqual(rate, 20.0, delta=1e-9)
        for rate in after:
            self.assertAlmostEqual(rate, 10.0, delta=1e-9)
        # The branch shear from the liquefied state runs at the liquefied rate.
        branch = os.path.join(self.dir, "branch.h5")
        run("dem-shear", "--config", self.config, "--in",
            os.path.join(self.dir, "liquefied_half.h5"), "--out", branch, "--to-strain",
            "-0.03", "--set", "cyclic.liquefied_strain_rate=10")
        rates = {abs(float(r["shear_rate"])) for r in self.series(branch, "shear_to_-0.030000")}
        self.assertTrue(rates)
        for rate in rates:
            self.assertAlmostEqual(rate, 10.0, delta=1e-9)
        # The same rate as before the onset leaves the stage as it is without the key.
        _, plain, _ = self.cyclic("liquefied_unset", *residual)
        _, same, _ = self.cyclic("liquefied_same", *residual, "cyclic.liquefied_strain_rate=20")
        self.assertEqual(plain["state_hash"], same["state_hash"])

    def test_the_default_end_is_the_count_of_cycles(self):
        summary, _, _ = self.cyclic("count")
        self.assertEqual(summary["end"], "cycles")
        self.assertEqual(summary["cycles"], 2)  # tiny.json's cyclic.cycles
        self.assertNotIn("end_strain_target", summary)

    def test_the_residual_strain_end_stops_at_tau_zero_past_the_threshold(self):
        # CSR 0.45: tiny liquefies in its third cycle (at 0.25 it does not within 20)
        summary, state, _ = self.cyclic("residual", 'cyclic.end="residual_strain"',
                                        "cyclic.end_strain=-0.004", "cyclic.max_cycles=20",
                                        "cyclic.csr=0.45")
        self.assertEqual(summary["end"], "residual_strain")
        self.assertEqual(summary["end_strain_target"], -0.004)
        self.assertGreaterEqual(summary["half_cycles_to_initial_liquefaction"], 0)
        self.assertLessEqual(summary["residual_strain"], -0.004)
        self.assertLess(summary["cycles"], 20)
        # tau_amp = CSR p'0 = 0.45 x 100 kPa
        self.assertLessEqual(abs(state["tau"]), 0.05 * 0.45 * 1e5)
        # the last reversal before the end was at -tau_amp, not at the strain cap
        last = summary["reversals"][-1]
        self.assertLess(last["tau"], 0)
        self.assertFalse(last["strain_limited"])

    def test_a_threshold_never_reached_ends_after_max_cycles_with_a_warning(self):
        summary, _, stderr = self.cyclic("limit", 'cyclic.end="residual_strain"',
                                         "cyclic.end_strain=-0.9", "cyclic.max_cycles=3")
        self.assertEqual(summary["end"], "max_cycles")
        self.assertEqual(summary["cycles"], 3)
        self.assertIn("cyclic.max_cycles = 3", stderr)


if __name__ == "__main__":
    SOURCE, BIN = sys.argv[1], sys.argv[2]
    unittest.main(argv=sys.argv[:1])
