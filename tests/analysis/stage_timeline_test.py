"""analysis/stage_timeline.py: span, idle core-seconds and the critical path of a run."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "analysis",
                      "stage_timeline.py")


def event(output, start, end, wall, input_="", threads=1, status="ok", by_threads=None):
    e = {"output": f"runs/x/{output}.h5", "input": f"runs/x/{input_}.h5" if input_ else "",
         "start_utc": f"2026-01-01T00:{start // 60:02d}:{start % 60:02d}Z",
         "end_utc": f"2026-01-01T00:{end // 60:02d}:{end % 60:02d}Z", "wall_s": wall,
         "threads": threads, "status": status}
    if by_threads:
        e["wall_s_by_threads"] = by_threads
    return json.dumps(e)


class Timeline(unittest.TestCase):
    def run_on(self, lines, cores=2):
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "events.jsonl")
            with open(path, "w") as f:
                f.write("\n".join(lines) + "\n")
            done = subprocess.run([sys.executable, SCRIPT, path, "--cores", str(cores)],
                                  capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        return dict(line.split(": ", 1) for line in done.stdout.splitlines())

    def test_a_chain_and_a_branch_beside_it(self):
        # specimen 0-100 s on two threads, then a (100-160) beside b (100-130), both from it;
        # a failed attempt of c does not count. Cores busy: 200 + 60 + 30 of 2 x 160.
        out = self.run_on([
            event("specimen", 0, 100, 100.0, threads=2, by_threads={"2": 100.0}),
            event("c", 100, 110, 10.0, "specimen", status="failed"),
            event("a", 100, 160, 60.0, "specimen"),
            event("b", 100, 130, 30.0, "specimen"),
        ])
        self.assertEqual(out["stages"], "3")
        self.assertTrue(out["span"].startswith("160 s"))
        self.assertEqual(out["stage time"], "190 s")
        self.assertEqual(out["idle core-seconds"], "30")
        self.assertTrue(out["critical path"].startswith("160 s: specimen (100 s) -> a (60 s)"),
                        out["critical path"])

    def test_shared_cores_count_the_threads_of_each_spell(self):
        out = self.run_on([event("a", 0, 50, 50.0, threads=2,
                                 by_threads={"1": 20.0, "2": 30.0})])
        self.assertTrue(out["core-seconds used"].startswith("80 of 2 x 50"), out)

    def test_several_logs_are_one_schedule_with_each_folder_s_own_chains(self):
        # Two seeds' folders with the same checkpoint names: 4 stages, not 2, and the critical
        # path follows seed2's own chain (its a reads seed2's specimen, not seed1's).
        def seed(folder, lines):
            return [line.replace("runs/x/", f"runs/{folder}/") for line in lines]
        with tempfile.TemporaryDirectory() as folder:
            paths = []
            for name, lines in (("seed1", [event("specimen", 0, 40, 40.0),
                                           event("a", 40, 60, 20.0, "specimen")]),
                                ("seed2", [event("specimen", 0, 50, 50.0),
                                           event("a", 50, 110, 60.0, "specimen")])):
                paths.append(os.path.join(folder, name + ".jsonl"))
                with open(paths[-1], "w") as f:
                    f.write("\n".join(seed(name, lines)) + "\n")
            done = subprocess.run([sys.executable, SCRIPT, *paths, "--cores", "2"],
                                  capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        out = dict(line.split(": ", 1) for line in done.stdout.splitlines())
        self.assertEqual(out["stages"], "4")
        self.assertEqual(out["stage time"], "170 s")
        # 2 x 110 - 170
        self.assertEqual(out["idle core-seconds"], "50")
        self.assertTrue(out["critical path"].startswith(
            "110 s: seed2/specimen (50 s) -> seed2/a (60 s)"), out["critical path"])

    def test_a_log_without_a_finished_stage_is_an_error(self):
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "events.jsonl")
            with open(path, "w") as f:
                f.write(event("a", 0, 5, 5.0, status="failed") + "\n")
            done = subprocess.run([sys.executable, SCRIPT, path], capture_output=True, text=True)
        self.assertNotEqual(done.returncode, 0)
        self.assertIn("no successful stage event", done.stderr)


if __name__ == "__main__":
    unittest.main()
