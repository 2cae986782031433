"""Unit tests of bench/bench_accuracy.py's choice: the reference and its replica are the
yardstick and never the choice; without a setting within the tolerances the most accurate one
is named instead (run by CTest with Debian's python3)."""
import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench"))
import bench_accuracy  # noqa: E402


def row(name, role, error, wall, ok=True, meets=False):
    return {"setting": name, "role": role, "error": error, "wall_s": wall,
            "status": "ok" if ok else "failed: guard", "meets_tolerance": meets}


class Choice(unittest.TestCase):
    def test_the_fastest_setting_within_the_tolerances_that_is_not_the_yardstick(self):
        rows = [row("ref", "reference", 0.0, 600, meets=True),
                row("replica", "replica", 0.03, 590, meets=True),
                row("slow", "fixed", 0.02, 150, meets=True),
                row("fast", "fixed", 0.025, 40, meets=True),
                row("faster", "fixed", 0.3, 10)]
        chosen, closest = bench_accuracy.choose(rows)
        self.assertEqual(chosen["setting"], "fast")
        self.assertEqual(closest["setting"], "slow")

    def test_none_within_names_the_most_accurate_that_ran(self):
        rows = [row("ref", "reference", 0.0, 600, meets=True),
                row("replica", "replica", 0.03, 590, meets=True),
                row("broken", "fixed", float("inf"), float("nan"), ok=False),
                row("inertial", "inertial", 0.036, 159),
                row("fixed", "fixed", 0.05, 148)]
        chosen, closest = bench_accuracy.choose(rows)
        self.assertIsNone(chosen)
        self.assertEqual(closest["setting"], "inertial")


if __name__ == "__main__":
    unittest.main()
