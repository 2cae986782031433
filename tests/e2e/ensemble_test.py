#!/usr/bin/env python3
"""make ensemble EXP=tiny with two seeds, driven through make as a user would (run by CTest
with Debian's python3): the tables' columns, n = 2 with the CI explained rather than made up,
the engine of every seed, the calibrated and predicted kinds, the series, stages and figures;
the second seed's monotonic shears stopped at ENSEMBLE_STRAIN while the first runs the
experiment's; a second make runs no stage; bad input gives one line and a non-zero exit.

Usage: ensemble_test.py SOURCE_DIR BUILD_DIR
"""
import gzip
import os
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_driver  # noqa: E402

SOURCE = BUILD = None  # set from the command line
STRAIN = 0.005  # below tiny's monotonic.max_strain of 1 %


def make(*args):
    return make_driver.make(SOURCE, BUILD, *args)


read_csv = make_driver.read_csv


def own_strain(series_csv):
    """The strain a checkpoint's own stage travelled: last minus first sample of its segment."""
    header, rows = read_csv(series_csv)
    own = [r for r in rows if r["segment"] == rows[-1]["segment"]]
    return float(own[-1]["strain_zx"]) - float(own[0]["strain_zx"])


class Ensemble(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scratch = tempfile.TemporaryDirectory(prefix="ensemble_test_")
        cls.runs = os.path.join(cls.scratch.name, "runs")
        started = time.monotonic()
        cls.done = make("ensemble", "EXP=tiny", f"RUNS={cls.runs}", f"ENSEMBLE_STRAIN={STRAIN}")
        cls.seconds = time.monotonic() - started
        cls.out = os.path.join(cls.runs, "tiny-ensemble")
        if cls.done.returncode == 0:
            print(f"make ensemble EXP=tiny (two seeds): {cls.seconds:.0f} s", file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        cls.scratch.cleanup()

    def setUp(self):
        self.assertEqual(self.done.returncode, 0, self.done.stderr[-3000:])

    def test_seeds_csv_has_every_column_and_one_row_per_seed(self):
        header, rows = read_csv(os.path.join(self.out, "seeds.csv"))
        for column in ("seed", "engine", "n_grains", "e0", "D_r", "N_L", "cycles_to_a",
                       "a_strain", "a_tau_kPa", "Ps_zero", "Pr_zero", "Ps_recovery",
                       "Pr_recovery", "Z_recovery", "A_cons", "A_a", "A_b", "A_c", "A_d", "A_e",
                       "A_sign_change_strain", "cyclic_end"):
            self.assertIn(column, header)
        self.assertEqual([r["seed"] for r in rows], ["1", "2"])
        for r in rows:
            self.assertTrue(r["engine"].strip(), "a seed without its engine version")
            self.assertEqual(r["n_grains"], "200")
            self.assertGreater(float(r["e0"]), 0.5)
            self.assertEqual(r["cyclic_end"], "cycles")
            self.assertEqual(r["cycles_to_a"], "2")  # tiny's cyclic.cycles
            for column in ("a_strain", "a_tau_kPa", "A_cons", "A_a", "A_b", "A_c"):
                float(r[column])  # present for every seed of tiny's DAG
            self.assertEqual(r["A_d"], "")  # tiny has the branches b and c only
            self.assertEqual(r["D_r"], "")  # no density range of tiny
        self.assertNotEqual(rows[0]["A_cons"], rows[1]["A_cons"], "two seeds gave one specimen")

    def test_summary_has_n_2_an_explained_ci_and_the_kinds(self):
        header, rows = read_csv(os.path.join(self.out, "summary.csv"))
        self.assertEqual(header[:10], ["metric", "n", "median", "ci_low", "ci_high", "min",
                                       "max", "paper", "kind", "verdict"])
        by = {r["metric"]: r for r in rows}
        for metric in ("e0", "cycles_to_a", "a_strain", "A_cons", "A_a", "A_b", "A_c"):
            self.assertEqual(by[metric]["n"], "2", metric)
            self.assertEqual((by[metric]["ci_low"], by[metric]["ci_high"]), ("", ""), metric)
            float(by[metric]["median"])
            self.assertLessEqual(float(by[metric]["min"]), float(by[metric]["max"]))
        self.assertEqual(by["a_strain"]["verdict"], "n = 2 < 3: no CI")
        self.assertEqual(by["A_d"]["n"], "0")
        for r in rows:
            self.assertIn(r["kind"], ("calibrated", "predicted"))
            if r["kind"] == "calibrated":
                self.assertEqual(r["verdict"], "calibrated")
            self.assertNotIn("agreement", r["verdict"] if r["kind"] == "calibrated" else "")
        self.assertEqual({m for m, r in by.items() if r["kind"] == "calibrated"},
                         {"cycles_to_a", "e0", "D_r"})
        self.assertEqual(by["a_strain"]["paper"], "-0.051")
        self.assertEqual(by["N_L"]["verdict"], "no paper value")

    def test_series_stages_figures_and_the_markdown(self):
        for seed in (1, 2):
            header, rows = read_csv(os.path.join(self.out, "series", f"a_seed{seed}.csv"))
            self.assertEqual(header, ["time_s", "step", "cycles", "gamma_zx", "tau_kPa", "p_kPa",
                                      "void_ratio", "P_s", "P_r", "Z"])
            self.assertGreater(len(rows), 10)
        header, rows = read_csv(os.path.join(self.out, "stages.csv"))
        self.assertEqual(header, ["seed", "checkpoint", "stage", "steps", "wall_s", "threads",
                                  "start_utc", "end_utc", "series_rows"])
        # tiny's DAG: specimen, consolidated, a, b, c, three recons, 8 monotonic shears
        for seed in ("1", "2"):
            self.assertEqual(len([r for r in rows if r["seed"] == seed]), 16)
        self.assertTrue(all(r["start_utc"] and r["end_utc"] and r["threads"] for r in rows))
        for figure in ("ensemble_contacts.png", "ensemble_anisotropy.png"):
            self.assertGreater(os.path.getsize(os.path.join(self.out, figure)), 10000)
        with open(os.path.join(self.out, "ensemble.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("2 seeds (1, 2)", text)
        self.assertIn("seed 1: cycles, seed 2: cycles", text)
        self.assertIn("| cycles_to_a | 2 |", text)

    def test_only_the_first_seed_shears_monotonically_to_the_experiments_strain(self):
        for seed, expected in ((1, 0.01), (2, STRAIN)):
            for state in ("cons", "a", "c"):
                travelled = own_strain(os.path.join(self.runs, f"tiny-seed{seed}", "tables",
                                                    f"mono_{state}_pos.series.csv"))
                self.assertAlmostEqual(travelled, expected, delta=2e-4, msg=(seed, state))

    def test_the_first_seeds_report_says_where_it_sits_in_the_ensemble(self):
        done = make("figures", "EXP=tiny-seed1", f"RUNS={self.runs}", f"FIG_ENSEMBLE={self.out}")
        self.assertEqual(done.returncode, 0, done.stderr[-3000:])
        with open(os.path.join(self.runs, "tiny-seed1", "report.md"), encoding="utf-8") as f:
            text = f.read()
        self.assertIn("## This specimen in its ensemble", text)
        self.assertIn("This run is seed 1 of the ensemble", text)
        self.assertNotIn("Not this run's engine", text)
        _, rows = read_csv(os.path.join(self.out, "seeds.csv"))
        rank = 1 if float(rows[0]["e0"]) <= float(rows[1]["e0"]) else 2
        self.assertIn(f"| void ratio after generation (`e0`) | {float(rows[0]['e0']):.4f} | "
                      f"{rank} of 2 |", text)

    def test_a_seed_whose_run_is_gone_joins_from_its_published_tables(self):
        kept = os.path.join(self.out, "seeds", "tiny-seed1", "tables")
        with gzip.open(os.path.join(kept, "mono_a_pos.series.csv.gz"), "rt") as f:
            segments = {line.split(",")[1] for line in f.read().splitlines()[1:]}
        self.assertEqual(len(segments), 1, "a kept series holds more than its own segment")
        with open(os.path.join(self.out, "seeds.csv"), encoding="utf-8") as f:
            before = f.read()
        gone = os.path.join(self.runs, "tiny-seed1")
        moved = gone + ".moved"
        os.rename(gone, moved)
        try:
            done = make("ensemble", "EXP=tiny", f"RUNS={self.runs}", "SEEDS=2",
                        "ENSEMBLE_WITH=1", f"ENSEMBLE_STRAIN={STRAIN}")
        finally:
            os.rename(moved, gone)
        self.assertEqual(done.returncode, 0, done.stderr[-3000:])
        self.assertNotIn("bin/dem-specimen", done.stdout)
        with open(os.path.join(self.out, "seeds.csv"), encoding="utf-8") as f:
            self.assertEqual(f.read(), before)

    def test_a_second_make_runs_no_stage(self):
        again = make("-n", "ensemble", "EXP=tiny", f"RUNS={self.runs}",
                     f"ENSEMBLE_STRAIN={STRAIN}")
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertNotIn("bin/dem-specimen", again.stdout)
        self.assertNotIn("bin/dem-shear", again.stdout)
        self.assertNotIn("bin/dem-cyclic", again.stdout)

    def test_bad_input_gives_one_line_and_a_non_zero_exit(self):
        script = os.path.join(SOURCE, "analysis", "ensemble.py")
        for args, why in (([os.path.join(self.runs, "tiny-ensemble")], "not a seed's run folder"),
                          ([os.path.join(self.runs, "tiny-seed7")], "tables is missing"),
                          ([os.path.join(self.runs, "tiny-seed1"), "--calibrated", "speed"],
                           "--calibrated: no metric speed")):
            done = subprocess.run(["/usr/bin/python3", script, *args, "--out",
                                   os.path.join(self.scratch.name, "bad")],
                                  capture_output=True, text=True)
            self.assertEqual(done.returncode, 1)
            self.assertEqual(len(done.stderr.strip().splitlines()), 1, done.stderr)
            self.assertIn(why, done.stderr)


if __name__ == "__main__":
    SOURCE, BUILD = sys.argv[1], sys.argv[2]
    unittest.main(argv=sys.argv[:1])
