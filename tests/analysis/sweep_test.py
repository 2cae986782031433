"""pipeline/make/study.py: a sweep's branches, the stages they share, the make fragment and the
refusals of bad sweep files. Runs no stage: make -n reads the fragment against stand-in
binaries."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(SOURCE, "pipeline", "make"))
sys.path.insert(0, os.path.join(SOURCE, "analysis"))
import study as sweep  # noqa: E402
import sweep_summary  # noqa: E402


def write(path, content):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(content if isinstance(content, str) else json.dumps(content))
    return path


class SweepTest(unittest.TestCase):
    def setUp(self):
        self.scratch = tempfile.TemporaryDirectory()
        self.root = self.scratch.name
        self.bin = os.path.join(self.root, "bin")
        for tool in ("dem-specimen", "dem-consolidate", "dem-cyclic"):
            write(os.path.join(self.bin, tool), "")
        self.experiments = os.path.join(SOURCE, "experiments")
        self.runs = os.path.join(self.root, "runs")

    def tearDown(self):
        self.scratch.cleanup()

    def dry_run(self, makefile, *variables):
        """What make would run for the sweep: the stand-in binaries are never executed. The
        test may itself run under make (make test): the parent's flags are not passed on, so
        the output is the commands alone."""
        environment = {k: v for k, v in os.environ.items()
                       if k not in ("MAKEFLAGS", "MAKELEVEL", "MFLAGS")}
        dry = subprocess.run(["make", "-n", "--no-print-directory", "-f", makefile,
                              "sweep-targets", *variables], capture_output=True, text=True,
                             cwd=self.root, env=environment)
        self.assertEqual(dry.returncode, 0, dry.stderr)
        return dry

    def sweep_file(self, content, name="study"):
        return write(os.path.join(self.root, name + ".json"), content)

    def test_specimens_are_shared_by_the_branches_that_differ_only_later(self):
        path = self.sweep_file({
            "experiment": "tiny",
            "grid": {"numerics.seed": [1, 2, 3], "cyclic.csr": [0.15, 0.25]},
            "set": {"cyclic.stop_at_liquefaction": True}})
        loaded = sweep.load_sweep(path)
        self.assertEqual(len(sweep.points(loaded)), 6)
        makefile = sweep.write_makefile(loaded, self.runs, self.bin, self.experiments)
        with open(makefile, encoding="utf-8") as f:
            text = f.read()
        rules = [line.split(":")[0] for line in text.splitlines()
                 if line.endswith(".h5") is False and ".h5:" in line]
        specimens = [r for r in rules if r.endswith("specimen.h5")]
        consolidations = [r for r in rules if r.endswith("consolidated.h5")]
        cyclic = [r for r in rules if r.endswith("/a.h5")]
        # seeds are read by every stage, so they name the specimen's folder; the CSR only
        # names the cyclic stage's.
        self.assertEqual((len(specimens), len(consolidations), len(cyclic)), (3, 3, 6))
        self.assertIn("seed_2", specimens[1])
        self.assertTrue(all("csr" not in r for r in specimens + consolidations))
        # Every override reaches the stages that read its section, and only those.
        self.assertIn("--set cyclic.csr=0.15", text)
        commands = [line for line in text.splitlines() if line.startswith("\t")]
        for command in commands:
            if "dem-specimen" in command:
                self.assertNotIn("cyclic.", command)
            self.assertIn("--set numerics.seed=", command)
        dry = self.dry_run(makefile)
        self.assertEqual(dry.stdout.count("dem-specimen"), 3)
        self.assertEqual(dry.stdout.count("dem-cyclic"), 6)

    def test_listed_points_join_the_grid_and_share_its_stages(self):
        path = self.sweep_file({
            "experiment": "tiny",
            "grid": {"specimen.generation_mu": [0.1, 0.2]},
            "points": [{"specimen.generation_mu": 0.2}, {"specimen.generation_mu": 0.3,
                                                          "cyclic.csr": 0.3}]})
        loaded = sweep.load_sweep(path)
        self.assertEqual(len(sweep.points(loaded)), 4)
        self.assertEqual(sweep.point_keys(loaded), ["specimen.generation_mu", "cyclic.csr"])
        makefile = sweep.write_makefile(loaded, self.runs, self.bin, self.experiments)
        dry = self.dry_run(makefile)
        # 0.2 is listed and in the grid: one specimen for both.
        self.assertEqual(dry.stdout.count("dem-specimen"), 3)
        self.assertEqual(dry.stdout.count("dem-cyclic"), 3)

    def test_a_changed_section_restamps_only_its_stages(self):
        path = self.sweep_file({"experiment": "tiny", "grid": {"cyclic.csr": [0.2]}})
        loaded = sweep.load_sweep(path)
        sweep.write_makefile(loaded, self.runs, self.bin, self.experiments)
        folder = os.path.join(self.runs, "study")
        stamps = {name: os.path.getmtime(os.path.join(dirpath, name))
                  for dirpath, _, names in os.walk(folder) for name in names
                  if name.endswith(".overrides.json")}
        self.assertEqual(set(stamps), {"specimen.overrides.json", "consolidated.overrides.json",
                                       "a.overrides.json"})
        os.utime(os.path.join(folder, "specimen.overrides.json"), (1, 1))
        sweep.write_makefile(loaded, self.runs, self.bin, self.experiments)
        self.assertEqual(os.path.getmtime(os.path.join(folder, "specimen.overrides.json")), 1)

    def test_slurm_launch_prefixes_each_stage_and_local_runs_it_as_it_is(self):
        path = self.sweep_file({"experiment": "tiny", "grid": {"cyclic.csr": [0.2, 0.3]},
                                "stages": ["specimen", "consolidated", "a"]})
        makefile = sweep.write_makefile(sweep.load_sweep(path), self.runs, self.bin,
                                        self.experiments)
        local = self.dry_run(makefile).stdout.splitlines()
        self.assertTrue(all(line.startswith(os.path.join(self.bin, "dem-")) for line in local),
                        local)
        slurm = self.dry_run(makefile, "LAUNCH=slurm")
        launcher = os.path.join(SOURCE, "pipeline", "make", "launch-stage")
        names = []
        for local_line, slurm_line in zip(local, slurm.stdout.splitlines()):
            prefix, _, command = slurm_line.partition(" -- ")
            self.assertEqual(command, local_line)
            words = prefix.split()
            self.assertEqual(words[:2], [launcher, "--job-name"])
            names.append(words[2])
        self.assertEqual(sorted(names), ["study/consolidated", "study/csr_0.2/a",
                                         "study/csr_0.3/a", "study/specimen"])

    def test_another_base_experiment_runs_into_a_folder_of_its_own(self):
        path = self.sweep_file({"experiment": "tiny", "grid": {"cyclic.csr": [0.2, 0.3]},
                                "figure": "liquefaction_curve"}, name="curve")
        self.assertEqual(sweep.load_sweep(path)["name"], "curve")
        other = sweep.load_sweep(path, "quick")
        self.assertEqual((other["name"], other["experiment"]), ("curve-quick", "quick"))
        makefile = sweep.write_makefile(other, self.runs, self.bin, self.experiments)
        self.assertEqual(makefile, os.path.join(self.runs, "curve-quick", "sweep.mk"))
        with open(makefile, encoding="utf-8") as f:
            self.assertIn(os.path.join(self.experiments, "quick.json"), f.read())

    def test_folder_names_are_safe_for_make(self):
        name = sweep.slug([("branches.residual_strains", [-0.03, 0.02]), ("cyclic.rate_mode",
                                                                          "inertial")])
        for character in "=:, \"[]$#":
            self.assertNotIn(character, name)
        self.assertIn("rate_mode_inertial", name)

    def test_recovered_reversals_run_from_the_liquefaction_to_the_first_capped_one(self):
        def reversal(strain, capped=False):
            return {"strain": strain, "tau": 0.0, "p": 0.0, "strain_limited": capped}
        summary = {"half_cycles_to_initial_liquefaction": 2,
                   "reversals": [reversal(0.001), reversal(-0.002), reversal(0.055),
                                 reversal(-0.115), reversal(0.15, True), reversal(-0.12)]}
        strains = sweep_summary.recovered_reversals(summary)
        self.assertEqual(len(strains), 2)
        self.assertAlmostEqual(strains[0], 5.5)
        self.assertAlmostEqual(strains[1], -11.5)
        self.assertEqual(sweep_summary.reversal_text(strains), "+5.5 -11.5")
        summary["half_cycles_to_initial_liquefaction"] = 4
        self.assertEqual(sweep_summary.reversal_text(sweep_summary.recovered_reversals(summary)), "none")
        summary["half_cycles_to_initial_liquefaction"] = -1
        self.assertIsNone(sweep_summary.recovered_reversals(summary))
        self.assertIsNone(sweep_summary.reversal_text(None))

    def test_points_without_a_number_for_the_first_key_stay_out_of_the_figure(self):
        rows = [{"walls": True, "e0": 0.74}, {"walls": False, "e0": 0.75},
                {"generation_mu": 0.1, "e0": 0.72}]
        sweep_summary.plot(rows, ["specimen.walls", "specimen.generation_mu"], self.root)
        self.assertFalse(os.path.exists(os.path.join(self.root, "summary.png")))
        rows += [{"walls": 0.5, "e0": 0.73}]
        sweep_summary.plot(rows, ["specimen.walls", "specimen.generation_mu"], self.root)
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            return
        self.assertTrue(os.path.exists(os.path.join(self.root, "summary.png")))

    def test_bad_sweep_files_are_refused_with_one_line(self):
        cases = [
            ({"experiment": "tiny"}, "grid"),
            ({"experiment": "tiny", "grid": {"csr": [1]}}, "dotted key"),
            ({"experiment": "tiny", "grid": {"cyclic.csr": []}}, "non-empty list"),
            ({"experiment": "tiny", "grid": {"cyclic.csr": [1]}, "extra": 1}, "unknown key"),
            ({"experiment": "tiny", "grid": {"cyclic.csr": [1]}, "stages": ["a"]}, "stages"),
            ("{not json", "study.json"),
            ({"experiment": "tiny", "grid": {"numerics.seed": [1, 2]},
              "figure": "liquefaction_curve"}, "cyclic.csr"),
            ({"experiment": "tiny", "grid": {"cyclic.csr": [0.2]}, "figure": "roses"},
             "'figure'"),
        ]
        for content, reason in cases:
            with self.subTest(content=content):
                path = self.sweep_file(content)
                result = subprocess.run([sys.executable, os.path.join(SOURCE, "pipeline",
                                                                      "make", "study.py"),
                                         "makefile", path, "--runs", self.runs],
                                        capture_output=True, text=True)
                self.assertEqual(result.returncode, 1)
                self.assertIn(reason, result.stderr)
                self.assertEqual(len(result.stderr.strip().splitlines()), 1, result.stderr)


if __name__ == "__main__":
    unittest.main()
