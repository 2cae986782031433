#!/usr/bin/env python3
"""analysis/onset_rate_check.py on real stages (run by CTest with Debian's python3): the tiny
experiment's cyclic stage stopped at initial liquefaction for three seeds at two rates, laid
out as make sweep lays out experiments/sweeps/paper-onset-rates.json
(seed_<n>/strain_rate_<r>/a.h5 and its events), then the tables.

Usage: onset_rate_check_test.py SOURCE_DIR BIN_DIR
"""
import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest

import make_driver

SOURCE = BIN = None  # set from the command line
RATES = (20.0, 10.0)  # tiny's cyclic.strain_rate and its half (1/s)
SEEDS = (1, 2, 3)


def run(*args):
    return make_driver.stage(BIN, *args)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class OnsetRateCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scratch = tempfile.TemporaryDirectory(prefix="onset_rate_check_test_")
        cls.root = cls.scratch.name
        config = os.path.join(SOURCE, "experiments", "tiny.json")
        for seed in SEEDS:
            folder = os.path.join(cls.root, f"seed_{seed}")
            os.makedirs(folder)
            specimen = os.path.join(folder, "specimen.h5")
            consolidated = os.path.join(folder, "consolidated.h5")
            seed_set = ["--set", f"numerics.seed={seed}"]
            run("dem-specimen", "--config", config, "--out", specimen, *seed_set)
            run("dem-consolidate", "--config", config, "--in", specimen, "--out", consolidated,
                *seed_set)
            for rate in RATES:
                out = os.path.join(folder, f"strain_rate_{rate:g}")
                os.makedirs(out)
                # CSR 0.45: tiny liquefies within a few cycles (at 0.25 it does not within 20)
                run("dem-cyclic", "--config", config, "--in", consolidated, "--out",
                    os.path.join(out, "a.h5"), "--events", os.path.join(out, "events.jsonl"),
                    *seed_set, "--set", "cyclic.stop_at_liquefaction=true", "--set",
                    "cyclic.cycles=30", "--set", "cyclic.csr=0.45", "--set",
                    f"cyclic.strain_rate={rate:g}")
        cls.done = subprocess.run(
            ["/usr/bin/python3", os.path.join(SOURCE, "analysis", "onset_rate_check.py"),
             cls.root, "--out", cls.root, "--bin", BIN], capture_output=True, text=True)

    @classmethod
    def tearDownClass(cls):
        cls.scratch.cleanup()

    def test_every_run_has_its_onset_within_the_half_cycle_its_stage_names(self):
        self.assertEqual(self.done.returncode, 0, self.done.stderr)
        runs = read_csv(os.path.join(self.root, "onset_rates.csv"))
        self.assertEqual(len(runs), len(SEEDS) * len(RATES))
        for row in runs:
            self.assertEqual(row["stopped_at_liquefaction"], "1")
            half_cycles = int(row["half_cycles"])
            n_l = float(row["N_L"])
            self.assertGreaterEqual(n_l, 0.5 * half_cycles)
            self.assertLessEqual(n_l, 0.5 * half_cycles + 0.5)

    def test_the_rate_and_its_half_are_paired_over_the_three_seeds(self):
        self.assertEqual(self.done.returncode, 0, self.done.stderr)
        rows = read_csv(os.path.join(self.root, "onset_rate_check.csv"))
        self.assertEqual(len(rows), 1)
        row = rows[0]
        self.assertEqual((float(row["rate"]), float(row["half_rate"])), RATES)
        self.assertEqual(row["n_seeds"], "3")
        self.assertEqual(float(row["tolerance"]), 0.5)
        self.assertIn(row["verdict"], ("passes", "fails"))
        # the median paired difference lies within its CI
        self.assertLessEqual(float(row["ci_low"]), float(row["median_diff"]))
        self.assertLessEqual(float(row["median_diff"]), float(row["ci_high"]))
        with open(os.path.join(self.root, "onset_rate_check.md"), encoding="utf-8") as f:
            self.assertIn("Each rate against its half", f.read())

    def test_a_folder_without_runs_is_one_line_and_a_non_zero_exit(self):
        with tempfile.TemporaryDirectory() as empty:
            done = subprocess.run(
                ["/usr/bin/python3", os.path.join(SOURCE, "analysis", "onset_rate_check.py"),
                 empty, "--out", empty, "--bin", BIN], capture_output=True, text=True)
        self.assertEqual(done.returncode, 1)
        self.assertEqual(len(done.stderr.strip().splitlines()), 1)
        self.assertIn("no finished", done.stderr)


if __name__ == "__main__":
    SOURCE, BIN = sys.argv[1], sys.argv[2]
    unittest.main(argv=sys.argv[:1])
