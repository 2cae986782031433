"""pipeline/make/study.py's side studies (experiments/studies/): the points a study file gives,
their overrides against the resolved experiment, the make rules, and the refusals of bad
variables and files. Runs no stage: make -n reads the rules.

Usage: study_test.py BUILD_DIR  (run by CTest with Debian's python3; needs bin/dem-config)
"""
import json
import os
import subprocess
import sys
import tempfile
import unittest

SOURCE = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
sys.path.insert(0, os.path.join(SOURCE, "pipeline", "make"))
import study  # noqa: E402

BUILD_DIR = None  # set from the command line
STUDIES = os.path.join(SOURCE, "experiments", "studies")
EXPERIMENTS = os.path.join(SOURCE, "experiments")


def resolved_tiny():
    done = subprocess.run([os.path.join(BUILD_DIR, "bin", "dem-config"), "--resolve",
                           os.path.join(EXPERIMENTS, "tiny.json")], capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout)


class SideStudies(unittest.TestCase):
    def setUp(self):
        self.scratch = tempfile.TemporaryDirectory()
        self.runs = os.path.join(self.scratch.name, "runs")
        self.bin = os.path.join(BUILD_DIR, "bin")
        self.tiny = resolved_tiny()

    def tearDown(self):
        self.scratch.cleanup()

    def load(self, name, given=None, run=None):
        return study.load_study(os.path.join(STUDIES, name + ".json"), "tiny", self.runs,
                                self.bin, EXPERIMENTS, given or {}, run)

    def dry_run(self, makefile, *variables):
        environment = {k: v for k, v in os.environ.items()
                       if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS")}
        done = subprocess.run(["make", "-n", "--no-print-directory", "-f", makefile,
                               "study-targets", *variables], capture_output=True, text=True,
                              env=environment)
        self.assertEqual(done.returncode, 0, done.stderr)
        return done.stdout.splitlines()

    def test_a_ladder_has_a_point_per_rate_and_a_replica_slowest_rate_first(self):
        ladder = self.load("rate-ladder", {"rates": "1 10,5", "strain": "0.02"})
        names = [p["name"] for p in ladder["points"]]
        self.assertEqual(names, ["mono_10_replica", "mono_1", "mono_5", "mono_10"])
        overrides = {p["name"]: dict(p["overrides"]) for p in ladder["points"]}
        self.assertEqual(overrides["mono_1"]["monotonic.strain_rate"], 1.0)
        self.assertEqual(overrides["mono_1"]["monotonic.max_strain"], 0.02)
        self.assertEqual(overrides["mono_1"]["numerics.threads"], 1)
        # The replica: the fastest rate and the experiment's time-step factor x 1.05, exactly.
        self.assertEqual(overrides["mono_10_replica"]["monotonic.strain_rate"], 10.0)
        self.assertEqual(overrides["mono_10_replica"]["numerics.dt_factor"],
                         self.tiny["numerics"]["dt_factor"] * 1.05)
        self.assertNotIn("numerics.dt_factor", overrides["mono_10"])
        folder = os.path.join(self.runs, "tiny", "rate-check", "ladder-consolidated-pos")
        self.assertEqual(ladder["folder"], folder)
        self.assertEqual(ladder["needs"], [os.path.join(self.runs, "tiny", "consolidated.h5")])
        self.assertTrue(all(p["stage"]["direction"] == "pos" for p in ladder["points"]))

    def test_a_ladder_starts_from_any_checkpoint_in_either_direction(self):
        ladder = self.load("rate-ladder", {"rates": "10 5", "start": "recon_a", "sense": "neg"})
        self.assertEqual(ladder["folder"],
                         os.path.join(self.runs, "tiny", "rate-check", "ladder-recon_a-neg"))
        self.assertEqual(ladder["needs"], [os.path.join(self.runs, "tiny", "recon_a.h5")])
        self.assertEqual(study.stage_words(ladder["points"][0]["stage"]), ["--monotonic", "-"])
        with self.assertRaisesRegex(study.SweepError, "variable 'sense' must be one of pos, neg"):
            self.load("rate-ladder", {"sense": "up"})
        with self.assertRaisesRegex(study.SweepError, "'from' must name a checkpoint"):
            self.load("rate-ladder", {"start": "../elsewhere/recon_a"})

    def test_each_point_is_a_target_with_its_stamp_and_runs_as_a_slurm_job(self):
        ladder = self.load("rate-ladder", {"rates": "10 1"})
        makefile = study.write_study_makefile(ladder, self.bin)
        folder = ladder["folder"]
        # The experiment's DAG makes the state the study starts from; here a stand-in.
        with open(ladder["needs"][0], "w", encoding="utf-8"):
            pass
        with open(os.path.join(folder, "mono_1.overrides.json"), encoding="utf-8") as f:
            stamp = json.load(f)
        self.assertEqual(stamp["overrides"]["monotonic.strain_rate"], 1.0)
        self.assertEqual(set(stamp["sections"]), {"material", "numerics", "monotonic"})
        local = [line for line in self.dry_run(makefile) if "dem-shear" in line]
        self.assertEqual(len(local), 3)
        self.assertTrue(all(line.startswith(os.path.join(self.bin, "dem-shear")) for line in local))
        self.assertTrue(all(f"--events {folder}/events.jsonl" in line for line in local))
        slurm = [line for line in self.dry_run(makefile, "LAUNCH=slurm") if "dem-shear" in line]
        launcher = os.path.join(SOURCE, "pipeline", "make", "launch-stage")
        names = []
        for local_line, slurm_line in zip(local, slurm):
            prefix, _, command = slurm_line.partition(" -- ")
            self.assertEqual(command, local_line)
            self.assertEqual(prefix.split()[:2], [launcher, "--job-name"])
            names.append(prefix.split()[2])
        folder_name = "tiny/rate-check/ladder-consolidated-pos"
        self.assertEqual(names, [f"{folder_name}/mono_10_replica", f"{folder_name}/mono_1",
                                 f"{folder_name}/mono_10"])
        # A stamp is rewritten only when what the point depends on changes.
        stamp_path = os.path.join(folder, "mono_1.overrides.json")
        os.utime(stamp_path, (1, 1))
        study.write_study_makefile(self.load("rate-ladder", {"rates": "10 1"}), self.bin)
        self.assertEqual(os.path.getmtime(stamp_path), 1)
        study.write_study_makefile(self.load("rate-ladder", {"rates": "10 1", "strain": "0.03"}),
                                   self.bin)
        self.assertNotEqual(os.path.getmtime(stamp_path), 1)

    def test_the_rate_check_halves_the_experiments_rates(self):
        check = self.load("rate-check")
        overrides = {p["name"]: dict(p["overrides"]) for p in check["points"]}
        self.assertEqual(overrides["a_half_rate"],
                         {"cyclic.strain_rate": self.tiny["cyclic"]["strain_rate"] / 2})
        self.assertEqual(overrides["mono_half_rate"],
                         {"monotonic.strain_rate": self.tiny["monotonic"]["strain_rate"] / 2})
        run = os.path.join(self.runs, "tiny")
        self.assertEqual(check["needs"], [os.path.join(run, n + ".h5")
                                          for n in ("a", "consolidated", "mono_cons_pos")])

    def test_a_point_can_start_from_another_point(self):
        recovery = self.load("recovery-check", {"travel": "0.2"})
        points = {p["name"]: p for p in recovery["points"]}
        folder = recovery["folder"]
        self.assertEqual(points["shear_half_rate"]["input"], os.path.join(folder, "liquefied.h5"))
        self.assertEqual(study.stage_words(points["shear_rate"]["stage"]), ["--travel", "0.2"])
        self.assertEqual(dict(points["shear_half_rate"]["overrides"])["cyclic.strain_rate"],
                         self.tiny["cyclic"]["strain_rate"] / 2)
        self.assertEqual(dict(points["liquefied"]["overrides"])["cyclic.cycles"], 60)
        # A count given on the command line stays an integer.
        liquefaction = self.load("liquefaction-check", {"cycles": "12"})
        self.assertEqual(liquefaction["points"][0]["name"], "a_12_cycles")
        self.assertIs(type(dict(liquefaction["points"][0]["overrides"])["cyclic.cycles"]), int)

    def test_the_stage_rates_run_each_stage_kind_at_half_its_rate_and_judge_it_by_a_shear(self):
        check = self.load("stage-rates")
        points = {p["name"]: p for p in check["points"]}
        run, folder = os.path.join(self.runs, "tiny"), check["folder"]
        self.assertEqual(folder, os.path.join(run, "rate-check", "stages"))
        words = {n: study.stage_words(p["stage"]) for n, p in points.items()}
        self.assertEqual(words["b_half_rate"], ["--to-strain", "-0.03"])
        self.assertEqual(words["recon_a_half_rate"], ["--section", "reconsolidation"])
        self.assertEqual(words["consolidated_half_rate"], ["--section", "consolidation"])
        overrides = {n: dict(p["overrides"]) for n, p in points.items()}
        self.assertEqual(overrides["b_half_rate"]["cyclic.strain_rate"],
                         self.tiny["cyclic"]["strain_rate"] / 2)
        for name, section in (("recon_a_half_rate", "reconsolidation"),
                              ("consolidated_half_rate", "consolidation")):
            self.assertEqual(overrides[name][section + ".max_strain_rate"],
                             self.tiny[section]["max_strain_rate"] / 2)
            self.assertEqual(overrides[name.replace("half_rate", "replica")]["numerics.dt_factor"],
                             self.tiny["numerics"]["dt_factor"] * 1.05)
        # Each variant's state is sheared from the study's own checkpoint; the references from
        # the run folder's.
        self.assertEqual(points["mono_a_neg_half_rate"]["input"],
                         os.path.join(folder, "recon_a_half_rate.h5"))
        self.assertEqual(points["mono_a_neg"]["input"], os.path.join(run, "recon_a.h5"))
        self.assertEqual(points["recon_b_replica"]["input"], os.path.join(folder, "b_replica.h5"))
        self.assertEqual(words["mono_b_neg_half_rate"], ["--monotonic", "-"])
        self.assertEqual(check["needs"], [os.path.join(run, n + ".h5") for n in (
            "a", "b", "consolidated", "recon_a", "recon_b", "specimen")])
        makefile = study.write_study_makefile(check, self.bin)
        for need in check["needs"]:  # stand-ins for the states the experiment's DAG makes
            with open(need, "w", encoding="utf-8"):
                pass
        lines = self.dry_run(makefile)
        self.assertEqual(sum("dem-shear" in l or "dem-consolidate" in l for l in lines), 20)
        self.assertTrue(any("dem-consolidate" in l and "--section reconsolidation" in l
                            and "recon_a_half_rate.h5" in l for l in lines), lines)

    def test_modulus_points_come_from_the_experiments_amplitudes(self):
        curve = self.load("modulus-curve")
        self.assertEqual(curve["folder"], os.path.join(self.runs, "tiny-modulus"))
        amplitudes = sorted(self.tiny["modulus"]["strain_amplitudes"])
        self.assertEqual([p["name"] for p in curve["points"]],
                         [f"gamma_{a:.2e}" for a in amplitudes])
        rates = [dict(p["overrides"])["cyclic.strain_rate"] for p in curve["points"]]
        # The same period for every amplitude: the rate is proportional to the amplitude.
        for a, r in zip(amplitudes, rates):
            self.assertAlmostEqual(r / a, rates[-1] / amplitudes[-1], delta=1e-12 * r / a)

    def test_seed_points_run_the_whole_dag_of_each_seed(self):
        seeds = self.load("seeds", {"seeds": "4 5", "scope": "cons"})
        makefile = study.write_study_makefile(seeds, self.bin, repository=SOURCE)
        with open(makefile, encoding="utf-8") as f:
            text = f.read()
        self.assertIn("study-targets: point-seed4 point-seed5", text)
        self.assertIn(f"EXP=tiny RUNS={self.runs} SEED=5 "
                      f"{os.path.join(self.runs, 'tiny-seed5', 'mono_cons_pos.h5')}", text)
        self.assertIn("EXP=tiny-seed5", text)
        self.assertIn("run-experiment", study.experiment_rule(
            self.load("seeds", {"seeds": "4"}), self.load("seeds", {"seeds": "4"})["points"][0],
            SOURCE)[2])

    def test_an_ensemble_stops_the_monotonic_shears_of_all_seeds_but_the_first(self):
        # tiny shears monotonically to 1 %: a strain below it shortens the later seeds' shears
        ensemble = self.load("ensemble", {"seeds": "3 1 2", "strain": "0.004"})
        text = open(study.write_study_makefile(ensemble, self.bin, repository=SOURCE),
                    encoding="utf-8").read()
        self.assertIn("study-targets: point-seed3 point-seed1 point-seed2", text)
        self.assertIn("SEED=3 run-experiment", text)
        self.assertIn("SEED=1 SETS=monotonic.max_strain=0.004 run-experiment", text)
        self.assertIn("SEED=2 SETS=monotonic.max_strain=0.004 run-experiment", text)
        # a strain beyond the experiment's own leaves every seed's shears as they are
        longer = self.load("ensemble", {"seeds": "1 2", "strain": "0.03"})
        text = open(study.write_study_makefile(longer, self.bin, repository=SOURCE),
                    encoding="utf-8").read()
        self.assertNotIn("SETS=", text)
        # a named figure seed: a subset of an ensemble's seeds keeps their shortened shears
        subset = self.load("ensemble", {"seeds": "3 4", "strain": "0.004", "figure_seed": "1"})
        text = open(study.write_study_makefile(subset, self.bin, repository=SOURCE),
                    encoding="utf-8").read()
        self.assertIn("SEED=3 SETS=monotonic.max_strain=0.004 run-experiment", text)
        self.assertIn("SEED=4 SETS=monotonic.max_strain=0.004 run-experiment", text)
        named = self.load("ensemble", {"seeds": "3 1 2", "strain": "0.004", "figure_seed": "2"})
        text = open(study.write_study_makefile(named, self.bin, repository=SOURCE),
                    encoding="utf-8").read()
        self.assertIn("SEED=2 run-experiment", text)
        self.assertIn("SEED=3 SETS=monotonic.max_strain=0.004 run-experiment", text)
        for bad in ("1.5", "-1"):
            with self.assertRaisesRegex(study.SweepError, "figure_seed"):
                broken = self.load("ensemble", {"seeds": "1", "figure_seed": bad})
                study.write_study_makefile(broken, self.bin, repository=SOURCE)
        full = self.load("ensemble", {"seeds": "1 2", "strain": "0.004", "scope": "all"})
        text = open(study.write_study_makefile(full, self.bin, repository=SOURCE),
                    encoding="utf-8").read()
        self.assertNotIn("SETS=", text)

    def test_an_ensemble_at_half_a_kinds_rate_scales_its_keys_from_the_seeds_folders(self):
        reuse = os.path.join(self.scratch.name, "full")
        half = self.load("ensemble-rate-check", {"seeds": "1 2", "strain": "0.004",
                                                 "kind": "cyclic", "reuse": reuse})
        text = open(study.write_study_makefile(half, self.bin, repository=SOURCE),
                    encoding="utf-8").read()
        # tiny's cyclic.strain_rate is 20 1/s; every seed, the first too, shortens its shears
        # (the figures are the ensemble's)
        self.assertIn("SEED=1 'SETS=monotonic.max_strain=0.004 cyclic.strain_rate=10.0' "
                      "run-experiment", text)
        self.assertIn("SEED=2 'SETS=monotonic.max_strain=0.004 cyclic.strain_rate=10.0' "
                      "run-experiment", text)
        self.assertIn(f"rate_kinds.py link-run {os.path.join(reuse, 'tiny-seed2')} "
                      f"{os.path.join(self.runs, 'tiny-seed2')}", text)
        for kind, words in (("monotonic", "SETS=monotonic.strain_rate=10.0"),
                            ("consolidation", "SETS=consolidation.max_strain_rate=0.5"),
                            ("reconsolidation", "SETS=reconsolidation.max_strain_rate=0.5")):
            other = self.load("ensemble-rate-check", {"seeds": "1", "kind": kind})
            text = open(study.write_study_makefile(other, self.bin, repository=SOURCE),
                        encoding="utf-8").read()
            self.assertIn(f"SEED=1 {words} run-experiment", text, kind)
        # with rate_mode inertial the inertial number and its cap are halved together
        inertial = dict(self.tiny)
        inertial["cyclic"] = {**self.tiny["cyclic"], "rate_mode": "inertial"}
        point = dict(half["points"][0])
        words = study.experiment_rule({**half, "resolved": inertial}, point, SOURCE)[3]
        self.assertIn("cyclic.target_inertial_number=5e-05 cyclic.strain_rate=10.0'", words)

    def test_bad_variables_and_studies_are_refused_with_one_line(self):
        bad = os.path.join(self.scratch.name, "bad.json")
        no_strain = os.path.join(self.scratch.name, "no_strain.json")
        cases = [
            ("rate-ladder", ["--var", "rates=10 fast"], "list of numbers"),
            ("rate-ladder", ["--var", "rates=10"], "at least 2"),
            ("rate-ladder", ["--var", "rates=10 -1"], "positive"),
            ("rate-ladder", ["--var", "strain=2"], "at most"),
            ("rate-ladder", ["--var", "speed=2"], "no variable speed"),
            ("rate-ladder", ["--var", "rates"], "NAME=VALUE"),
            ("ensemble-rate-check", ["--var", "kind=specimen"], "must be one of"),
            ("ensemble-rate-check", ["--var", "factor=0"], "must be positive"),
            (bad, [], "starts from '@nowhere'"),
            (no_strain, [], "point 'p': a to-strain stage needs a 'strain'"),
        ]
        with open(bad, "w", encoding="utf-8") as f:
            json.dump({"folder": "x", "stage": "cyclic",
                       "points": [{"name": "p", "from": "@nowhere"}]}, f)
        with open(no_strain, "w", encoding="utf-8") as f:
            json.dump({"folder": "x", "stage": {"run": "to-strain"}, "points": [{"name": "p"}]}, f)
        for name, extra, reason in cases:
            with self.subTest(name=name, extra=extra):
                path = name if name.endswith(".json") else os.path.join(STUDIES, name + ".json")
                done = subprocess.run(
                    [sys.executable, os.path.join(SOURCE, "pipeline", "make", "study.py"),
                     "makefile", path, "--experiment", "tiny", "--runs", self.runs,
                     "--bin", self.bin, "--experiments", EXPERIMENTS, *extra],
                    capture_output=True, text=True)
                self.assertEqual(done.returncode, 1, done.stderr)
                self.assertIn(reason, done.stderr)
                self.assertEqual(len(done.stderr.strip().splitlines()), 1, done.stderr)


if __name__ == "__main__":
    if len(sys.argv) > 1:
        BUILD_DIR = os.path.abspath(sys.argv.pop(1))
    if not BUILD_DIR or not os.access(os.path.join(BUILD_DIR, "bin", "dem-config"), os.X_OK):
        sys.exit("study_test: give the build folder (with bin/dem-config)")
    unittest.main()
