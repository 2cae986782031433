"""Unit tests of analysis/ensemble_density.py: N(D_r) over ensembles, censored seeds counted
apart (run by CTest with Debian's python3)."""
import csv
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "..", "analysis", "ensemble_density.py")
sys.path.insert(0, os.path.join(HERE, "..", "..", "analysis"))
import ensemble_density as ed  # noqa: E402

HEADER = ["seed", "engine", "n_grains", "e0", "D_r", "cyclic_end", "N_L", "cycles_to_a"]


def write_ensemble(root, name, rows):
    folder = os.path.join(root, name)
    os.makedirs(folder)
    with open(os.path.join(folder, "seeds.csv"), "w", encoding="utf-8", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(HEADER)
        writer.writerows(rows)
    return folder


class DensityPoints(unittest.TestCase):
    def setUp(self):
        self.scratch = tempfile.TemporaryDirectory(prefix="ensemble_density_test_")
        root = self.scratch.name
        # four seeds at D_r 57 %, one of them out of cycles before [a]
        self.loose = write_ensemble(root, "loose", [
            [1, "e1", 10000, 0.709, 0.57, "residual_strain", 7.8, 9],
            [2, "e1", 10000, 0.708, 0.575, "residual_strain", 8.2, 10],
            [3, "e1", 10000, 0.710, 0.565, "residual_strain", 8.1, 10],
            [4, "e1", 10000, 0.709, 0.57, "max_cycles", 10.6, 40]])
        # three seeds at D_r 62 %, one never liquefied
        self.dense = write_ensemble(root, "dense", [
            [1, "e1", 10000, 0.695, 0.62, "residual_strain", 12.0, 14],
            [2, "e1", 10000, 0.696, 0.615, "residual_strain", 13.0, 15],
            [3, "e1", 10000, 0.694, 0.625, "max_cycles", "", 40]])

    def tearDown(self):
        self.scratch.cleanup()

    def points(self, folder):
        return {p["metric"]: p for p in ed.point_rows(*ed.read_ensemble(folder))}

    def test_the_median_is_over_the_seeds_that_reached_the_event(self):
        loose = self.points(self.loose)
        self.assertEqual((loose["N_L"]["n_seeds"], loose["N_L"]["n_reached"]), (4, 4))
        self.assertAlmostEqual(loose["N_L"]["median"], 0.5 * (8.1 + 8.2))
        # seed 4's 40 is where its stage ran out of cycles, not a cycle count to [a]
        self.assertEqual(loose["cycles_to_a"]["n_reached"], 3)
        self.assertEqual(loose["cycles_to_a"]["median"], 10)
        self.assertAlmostEqual(loose["N_L"]["D_r_median"], 0.57)
        self.assertLessEqual(loose["N_L"]["ci_low"], loose["N_L"]["median"])
        self.assertGreaterEqual(loose["N_L"]["ci_high"], loose["N_L"]["median"])

    def test_fewer_than_three_values_give_no_ci(self):
        dense = self.points(self.dense)
        self.assertEqual(dense["N_L"]["n_reached"], 2)
        self.assertIsNone(dense["N_L"]["ci_low"])
        self.assertAlmostEqual(dense["N_L"]["median"], 12.5)

    def test_a_count_of_cycles_end_gives_no_cycles_to_a(self):
        self.assertIsNone(ed.reached_a({"cyclic_end": "cycles", "cycles_to_a": "10"}))
        self.assertEqual(ed.reached_a({"cyclic_end": "residual_strain", "cycles_to_a": "9"}), 9)

    def test_the_tool_writes_its_tables_and_figure(self):
        out = os.path.join(self.scratch.name, "out")
        done = subprocess.run([sys.executable, SCRIPT, self.loose, self.dense, "--out", out],
                              capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        for name in ("density_points.csv", "density_seeds.csv", "n_dr.md", "n_dr.png"):
            self.assertTrue(os.path.getsize(os.path.join(out, name)) > 0, name)
        with open(os.path.join(out, "density_points.csv"), encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual([(r["ensemble"], r["metric"]) for r in rows],
                         [("loose", "N_L"), ("loose", "cycles_to_a"),
                          ("dense", "N_L"), ("dense", "cycles_to_a")])
        self.assertFalse([n for n in os.listdir(out) if n.endswith(".tmp")])

    def test_a_folder_without_seeds_is_one_line_and_exit_1(self):
        done = subprocess.run([sys.executable, SCRIPT, self.scratch.name, "--out",
                               os.path.join(self.scratch.name, "out")],
                              capture_output=True, text=True)
        self.assertEqual(done.returncode, 1)
        self.assertEqual(len(done.stderr.strip().splitlines()), 1, done.stderr)
        self.assertIn("seeds.csv", done.stderr)


if __name__ == "__main__":
    unittest.main()
