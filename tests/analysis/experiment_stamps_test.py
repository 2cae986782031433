"""pipeline/make/experiment_stamps.py: stamps per stage group, the seed override of `make seeds`."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "pipeline", "make",
                      "experiment_stamps.py")
TINY = os.path.join(os.path.dirname(__file__), "..", "..", "experiments", "tiny.json")


def stamps(out, *extra):
    return subprocess.run([sys.executable, SCRIPT, TINY, out, *extra], capture_output=True,
                          text=True)


class Stamps(unittest.TestCase):
    def test_seed_override_reaches_every_stamp_and_only_changes_the_seed(self):
        with tempfile.TemporaryDirectory() as plain, tempfile.TemporaryDirectory() as seeded:
            self.assertEqual(stamps(plain).returncode, 0)
            self.assertEqual(stamps(seeded, "7").returncode, 0)
            for group in ("specimen", "consolidation", "cyclic", "monotonic"):
                a = json.load(open(os.path.join(plain, "params", group + ".json")))
                b = json.load(open(os.path.join(seeded, "params", group + ".json")))
                self.assertEqual(b["numerics"]["seed"], 7)
                b["numerics"]["seed"] = a["numerics"]["seed"]
                self.assertEqual(a, b)

    def test_a_set_reaches_the_stamps_and_the_stages_of_the_groups_that_read_it(self):
        with tempfile.TemporaryDirectory() as plain, tempfile.TemporaryDirectory() as short:
            self.assertEqual(stamps(plain, "2").returncode, 0)
            done = stamps(short, "2", "--set", "monotonic.max_strain=0.005")
            self.assertEqual(done.returncode, 0, done.stderr)
            mono = json.load(open(os.path.join(short, "params", "monotonic.json")))
            self.assertEqual(mono["monotonic"]["max_strain"], 0.005)
            for group in ("specimen", "consolidation", "cyclic", "branches", "reconsolidation"):
                self.assertEqual(open(os.path.join(plain, "params", group + ".json")).read(),
                                 open(os.path.join(short, "params", group + ".json")).read())
            dag = open(os.path.join(short, "dag.mk")).read()
            self.assertIn("SET_monotonic := --set monotonic.max_strain=0.005\n", dag)
            self.assertIn("SET_cyclic := \n", dag)
            self.assertIn("SET_monotonic := \n", open(os.path.join(plain, "dag.mk")).read())

    def test_a_malformed_set_is_refused(self):
        with tempfile.TemporaryDirectory() as out:
            for word, why in (("max_strain=0.1", "section.key=JSON"),
                              ("monotonic.max_strain=fast", "is not JSON")):
                done = stamps(out, "--set", word)
                self.assertNotEqual(done.returncode, 0)
                self.assertIn(why, done.stderr)

    def test_a_seed_that_is_not_an_integer_is_refused(self):
        with tempfile.TemporaryDirectory() as out:
            done = stamps(out, "two")
            self.assertNotEqual(done.returncode, 0)
            self.assertIn("SEED must be an integer", done.stderr)


if __name__ == "__main__":
    unittest.main()
