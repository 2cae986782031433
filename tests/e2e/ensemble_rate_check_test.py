#!/usr/bin/env python3
"""make ensemble-rate-check EXP=tiny with two seeds and the cyclic and monotonic kinds, driven
through make as a user would (run by CTest with Debian's python3): rate_check.csv's columns,
kinds, metrics, rates and verdict rule; each half-rate seed folder re-ran only its kind's stages
and what follows them, from the ensemble's own input checkpoints (the same files); the pairs
table is half − full; a second make runs no stage; bad input gives one line and a non-zero exit.

Usage: ensemble_rate_check_test.py SOURCE_DIR BUILD_DIR
"""
import json
import os
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_driver  # noqa: E402

SOURCE = BUILD = None  # set from the command line
ISSUE_COLUMNS = ["stage_kind", "metric", "rate", "half_rate", "n_seeds", "median_diff",
                 "ci_low", "ci_high", "tolerance", "verdict"]
KINDS = ("cyclic", "monotonic")


def make(*args):
    return make_driver.make(SOURCE, BUILD, *args)


read_csv = make_driver.read_csv


class EnsembleRateCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        sys.path.insert(0, os.path.join(SOURCE, "pipeline", "make"))
        import rate_kinds
        cls.rate_kinds = rate_kinds
        cls.scratch = tempfile.TemporaryDirectory(prefix="ensemble_rate_check_test_")
        cls.runs = os.path.join(cls.scratch.name, "runs")
        cls.args = ["ensemble-rate-check", "EXP=tiny", f"RUNS={cls.runs}",
                    f"RATE_KINDS={' '.join(KINDS)}"]
        started = time.monotonic()
        cls.done = make(*cls.args)
        cls.seconds = time.monotonic() - started
        cls.out = os.path.join(cls.runs, "tiny-ensemble")
        if cls.done.returncode == 0:
            print(f"make ensemble-rate-check EXP=tiny (two seeds, {', '.join(KINDS)}): "
                  f"{cls.seconds:.0f} s", file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        cls.scratch.cleanup()

    def setUp(self):
        self.assertEqual(self.done.returncode, 0, self.done.stderr[-3000:])

    def half(self, kind, seed):
        return os.path.join(self.runs, f"tiny-rate-{kind}", f"tiny-seed{seed}")

    def test_the_table_has_the_issues_columns_every_kind_and_its_metrics(self):
        header, rows = read_csv(os.path.join(self.out, "rate_check.csv"))
        self.assertEqual(header[:10], ISSUE_COLUMNS)
        self.assertEqual(list(dict.fromkeys(r["stage_kind"] for r in rows)), list(KINDS))
        for kind in KINDS:
            mine = [r for r in rows if r["stage_kind"] == kind]
            self.assertEqual([r["metric"] for r in mine], self.rate_kinds.METRICS[kind])
            for r in mine:
                # tiny shears at 20 1/s, cyclically and monotonically
                self.assertEqual((float(r["rate"]), float(r["half_rate"])), (20.0, 10.0))
                self.assertEqual(float(r["tolerance"]),
                                 self.rate_kinds.TOLERANCES[r["metric"]])
                self.assertIn(f"{kind}.strain_rate (1/s)", r["rate_keys"])
        by = {(r["stage_kind"], r["metric"]): r for r in rows}
        # both seeds have A after the first consolidation and at [a] at both rates
        for key in (("monotonic", "A_cons"), ("monotonic", "A_a"), ("cyclic", "A_a")):
            self.assertEqual(by[key]["n_seeds"], "2", key)
            float(by[key]["median_diff"])
        self.assertEqual(by[("cyclic", "A_d")]["n_seeds"], "0")  # tiny has no [d]

    def test_the_verdict_follows_the_ci_the_tolerance_and_the_pairs(self):
        _, rows = read_csv(os.path.join(self.out, "rate_check.csv"))
        for r in rows:
            n = int(r["n_seeds"])
            if int(r["seeds_one_rate_only"]):
                self.assertTrue(r["verdict"].startswith("fails: seed(s)"), r)
            elif r["ci_low"] == "":
                self.assertLess(n, 3)
                self.assertEqual(r["verdict"], f"n = {n} < 3: no CI")
            else:
                within = (-float(r["tolerance"]) <= float(r["ci_low"])
                          and float(r["ci_high"]) <= float(r["tolerance"]))
                self.assertEqual(r["verdict"], "passes" if within else "fails")

    def test_the_pairs_are_half_minus_full_by_seed(self):
        header, pairs = read_csv(os.path.join(self.out, "rate_check_pairs.csv"))
        self.assertEqual(header, ["stage_kind", "metric", "seed", "full_rate_value",
                                  "half_rate_value", "diff"])
        self.assertTrue(pairs)
        _, full = read_csv(os.path.join(self.out, "seeds.csv"))
        full = {r["seed"]: r for r in full}
        for p in pairs:
            self.assertAlmostEqual(float(p["full_rate_value"]), float(full[p["seed"]][p["metric"]]),
                                   places=5)
            if p["diff"]:
                self.assertAlmostEqual(float(p["diff"]), float(p["half_rate_value"])
                                       - float(p["full_rate_value"]), places=5)

    def test_only_the_kinds_stages_ran_again_from_the_same_input_checkpoints(self):
        for seed in (1, 2):
            full = os.path.join(self.runs, f"tiny-seed{seed}")
            same = lambda kind, name: os.path.samefile(  # noqa: E731
                os.path.join(full, name), os.path.join(self.half(kind, seed), name))
            # the cyclic kind: the consolidated state and the shears from it are the ensemble's
            for name in ("specimen.h5", "consolidated.h5", "mono_cons_pos.h5"):
                self.assertTrue(same("cyclic", name), (seed, name))
            for name in ("a.h5", "b.h5", "recon_a.h5", "mono_a_pos.h5"):
                self.assertFalse(same("cyclic", name), (seed, name))
            # the monotonic kind: every state before the monotonic shears is the ensemble's
            for name in ("consolidated.h5", "a.h5", "c.h5", "recon_a.h5", "recon_c.h5"):
                self.assertTrue(same("monotonic", name), (seed, name))
            for name in ("mono_cons_pos.h5", "mono_a_neg.h5", "mono_c_pos.h5"):
                self.assertFalse(same("monotonic", name), (seed, name))
            for kind in KINDS:
                with open(os.path.join(self.half(kind, seed), "params", f"{kind}.json"),
                          encoding="utf-8") as f:
                    self.assertEqual(json.load(f)[kind]["strain_rate"], 10.0)

    def test_the_seeds_table_has_the_reversals_and_A_at_1_and_3_percent(self):
        header, rows = read_csv(os.path.join(self.out, "seeds.csv"))
        for column in ("reversal_strain_1", "reversal_strain_3", "A_cons_1pct", "A_a_1pct",
                       "A_sign_change_strain_1pct", "A_cons_3pct", "A_sign_change_strain_3pct",
                       "ae_midpoint_strain", "recon_strain_a", "recon_strain_c"):
            self.assertIn(column, header)
        for r in rows:
            float(r["A_a_1pct"])  # tiny shears monotonically to 1 %
            self.assertEqual(r["A_a_3pct"], "")  # and not to 3 %
            # tiny stops at 1 %, so the 2 % column reads A at the shears' end: the 1 % value
            self.assertAlmostEqual(float(r["A_a_1pct"]), float(r["A_a"]), delta=1e-3)
            # the reconsolidation's servo moves the strain the branch left
            self.assertNotEqual(float(r["recon_strain_b"]), -0.004)
            self.assertAlmostEqual(float(r["recon_strain_b"]), -0.004, delta=0.002)
        with open(os.path.join(self.out, "rate_check.md"), encoding="utf-8") as f:
            self.assertIn("**cyclic** (cyclic.strain_rate (1/s): 20 → 10)", f.read())

    def test_a_second_make_runs_no_stage(self):
        again = make("-n", *self.args)
        self.assertEqual(again.returncode, 0, again.stderr)
        for tool in ("bin/dem-specimen", "bin/dem-consolidate", "bin/dem-shear",
                     "bin/dem-cyclic"):
            self.assertNotIn(tool, again.stdout)

    def test_bad_input_gives_one_line_and_a_non_zero_exit(self):
        script = os.path.join(SOURCE, "analysis", "ensemble_rate_check.py")
        seed1 = os.path.join(self.runs, "tiny-seed1")
        cases = (([seed1, "--half", f"specimen={self.runs}"], "no stage kind 'specimen'"),
                 ([seed1, "--half", "cyclic"], "--half needs KIND=RUNS_ROOT"),
                 ([seed1, "--half", f"cyclic={self.scratch.name}"], "no run of this seed"),
                 # the ensemble against itself: no rate was halved
                 ([seed1, "--half", f"cyclic={self.runs}"], "are not below"),
                 ([os.path.join(self.runs, "tiny-seed1"), "--half",
                   f"reconsolidation={os.path.join(self.runs, 'tiny-rate-cyclic')}"],
                  "are not below"))
        for args, why in cases:
            done = subprocess.run(["/usr/bin/python3", script, *args, "--out",
                                   os.path.join(self.scratch.name, "bad"), "--config",
                                   os.path.join(SOURCE, "experiments", "tiny.json"), "--bin",
                                   os.path.join(BUILD, "bin")],
                                  capture_output=True, text=True)
            self.assertEqual(done.returncode, 1, (args, done.stderr))
            self.assertEqual(len(done.stderr.strip().splitlines()), 1, done.stderr)
            self.assertIn(why, done.stderr)


if __name__ == "__main__":
    SOURCE, BUILD = sys.argv[1], sys.argv[2]
    unittest.main(argv=sys.argv[:1])
