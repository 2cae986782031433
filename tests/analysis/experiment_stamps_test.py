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

    def test_a_seed_that_is_not_an_integer_is_refused(self):
        with tempfile.TemporaryDirectory() as out:
            done = stamps(out, "two")
            self.assertNotEqual(done.returncode, 0)
            self.assertIn("SEED must be an integer", done.stderr)


if __name__ == "__main__":
    unittest.main()
