"""analysis/publish_reproduction.py: a new publication replaces the old one's own files and
keeps what other tools placed beside them."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "analysis",
                      "publish_reproduction.py")


def write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


class Publish(unittest.TestCase):
    def test_the_old_publication_is_replaced_and_its_neighbours_are_kept(self):
        with tempfile.TemporaryDirectory() as folder:
            run = os.path.join(folder, "runs", "x")
            write(os.path.join(run, "tables", "a.inspect.json"), json.dumps({"state_hash": "f00d"}))
            write(os.path.join(run, "figures", "fig3.png"), "png")
            write(os.path.join(run, "report.md"), "# new report\n![](figures/fig3.pdf)\n")
            out = os.path.join(folder, "docs", "reproduction")
            write(os.path.join(out, "report.md"), "# old report\n")
            write(os.path.join(out, "series", "gone.csv"), "stale\n")
            write(os.path.join(out, "calibration", "summary.md"), "calibration table\n")
            write(os.path.join(out, "notes.txt"), "a neighbour file\n")
            done = subprocess.run([sys.executable, SCRIPT, "--run", run, "--out", out],
                                  capture_output=True, text=True)
            self.assertEqual(done.returncode, 0, done.stderr)
            with open(os.path.join(out, "report.md")) as f:
                self.assertIn("new report", f.read())
            self.assertFalse(os.path.exists(os.path.join(out, "series", "gone.csv")))
            self.assertTrue(os.path.exists(os.path.join(out, "figures", "fig3.png")))
            with open(os.path.join(out, "hashes.txt")) as f:
                self.assertIn("a.h5  f00d", f.read())
            with open(os.path.join(out, "calibration", "summary.md")) as f:
                self.assertEqual(f.read(), "calibration table\n")
            self.assertTrue(os.path.exists(os.path.join(out, "notes.txt")))
            self.assertEqual([n for n in os.listdir(os.path.dirname(out)) if n != "reproduction"],
                             [])  # no staging or .old folder left

    def test_a_run_without_tables_is_a_clear_error(self):
        with tempfile.TemporaryDirectory() as folder:
            done = subprocess.run([sys.executable, SCRIPT, "--run", folder, "--out",
                                   os.path.join(folder, "out")], capture_output=True, text=True)
            self.assertNotEqual(done.returncode, 0)
            self.assertIn("is missing", done.stderr)


if __name__ == "__main__":
    unittest.main()
