"""Unit tests of analysis/ensemble_rate_check.py's pairing and verdicts and of
pipeline/make/rate_kinds.py (run by CTest with Debian's python3)."""
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "analysis"))
sys.path.insert(0, os.path.join(HERE, "..", "..", "pipeline", "make"))
import ensemble  # noqa: E402
import ensemble_rate_check as erc  # noqa: E402
import rate_kinds  # noqa: E402


class Pairing(unittest.TestCase):
    def test_runs_pair_by_seed_whatever_their_order(self):
        full = {2: {"N_L": 9.0}, 1: {"N_L": 8.0}}
        half = {1: {"N_L": 7.5}, 2: {"N_L": 8.0}}
        pairs = erc.pair_by_seed(full, half)
        self.assertEqual([p[0] for p in pairs], [1, 2])
        diffs, one_sided, rows = erc.paired_differences(pairs, "N_L")
        self.assertEqual(diffs, [-0.5, -1.0])  # half − full
        self.assertEqual(one_sided, [])
        self.assertEqual(rows, [(1, 8.0, 7.5, -0.5), (2, 9.0, 8.0, -1.0)])

    def test_a_seed_at_one_rate_only_is_refused(self):
        with self.assertRaisesRegex(erc.RateCheckError, "seed\\(s\\) 3 ran at one rate only"):
            erc.pair_by_seed({1: {}, 3: {}}, {1: {}})

    def test_a_metric_one_run_lacks_is_one_sided_and_neither_is_left_out(self):
        pairs = [(1, {"N_L": 8.0}, {"N_L": None}), (2, {"N_L": None}, {"N_L": None}),
                 (3, {"N_L": 8.0}, {"N_L": 8.25})]
        diffs, one_sided, rows = erc.paired_differences(pairs, "N_L")
        self.assertEqual(diffs, [0.25])
        self.assertEqual(one_sided, [1])
        self.assertEqual(rows, [(1, 8.0, None, None), (3, 8.0, 8.25, 0.25)])


class Verdicts(unittest.TestCase):
    def test_the_ci_within_the_tolerance_passes(self):
        self.assertEqual(erc.rate_verdict(-0.4, 0.3, "", 0.5), "passes")
        self.assertEqual(erc.rate_verdict(-0.5, 0.5, "", 0.5), "passes")

    def test_a_ci_reaching_past_the_tolerance_fails_on_either_side(self):
        self.assertEqual(erc.rate_verdict(-0.6, 0.3, "", 0.5), "fails")
        self.assertEqual(erc.rate_verdict(0.1, 0.51, "", 0.5), "fails")

    def test_without_a_ci_the_verdict_is_its_note(self):
        self.assertEqual(erc.rate_verdict(None, None, "n = 2 < 3: no CI", 0.5),
                         "n = 2 < 3: no CI")

    def test_a_seed_at_one_rate_only_fails(self):
        self.assertEqual(erc.rate_verdict(-0.1, 0.1, "", 0.5, [4]),
                         "fails: seed(s) 4 have it at one rate only")

    def test_a_metric_row_of_paired_seeds(self):
        # N_L of four seeds, each about a cycle earlier at half the rate: a real shift
        full = {s: {"N_L": v} for s, v in zip((1, 2, 3, 4), (9.0, 11.0, 12.0, 10.5))}
        half = {s: {"N_L": v} for s, v in zip((1, 2, 3, 4), (8.0, 9.5, 11.0, 9.5))}
        row, pair_rows = erc.metric_row("cyclic", "N_L", 20.0, 10.0, "cyclic.strain_rate (1/s)",
                                        erc.pair_by_seed(full, half))
        self.assertEqual(row["n_seeds"], 4)
        self.assertEqual(row["median_diff"], -1.0)
        self.assertEqual(row["tolerance"], 0.5)
        self.assertLessEqual(row["ci_low"], -1.0)
        self.assertLessEqual(row["ci_high"], -1.0)
        self.assertEqual(row["verdict"], "fails")
        self.assertEqual(len(pair_rows), 4)
        # the same seeds within a quarter cycle of each other pass
        close = {s: {"N_L": full[s]["N_L"] + d} for s, d in zip((1, 2, 3, 4),
                                                               (0.1, -0.2, 0.0, 0.2))}
        row, _ = erc.metric_row("cyclic", "N_L", 20.0, 10.0, "", erc.pair_by_seed(full, close))
        self.assertEqual(row["verdict"], "passes")
        self.assertEqual(list(row), erc.COLUMNS)

    def test_a_kind_passes_only_where_every_metric_passes(self):
        self.assertEqual(erc.kind_verdict([{"verdict": "passes"}] * 3), "passes")
        self.assertEqual(erc.kind_verdict([{"verdict": "passes"}, {"verdict": "fails"}]),
                         "fails")
        self.assertTrue(erc.kind_verdict([{"verdict": "passes"},
                                          {"verdict": "n = 2 < 3: no CI"}]).startswith("undecided"))


class RateKinds(unittest.TestCase):
    def test_every_metric_of_a_kind_has_a_tolerance_and_is_a_seeds_column(self):
        for kind, metrics in rate_kinds.METRICS.items():
            self.assertIn(kind, rate_kinds.KINDS)
            for metric in metrics:
                self.assertIn(metric, rate_kinds.TOLERANCES)
                self.assertIn(metric, ensemble.SEED_COLUMNS, metric)
        self.assertEqual(rate_kinds.TOLERANCES["N_L"], 0.5)
        self.assertEqual(rate_kinds.TOLERANCES["reversal_strain_1"], 0.01)
        self.assertEqual(rate_kinds.TOLERANCES["Ps_zero"], 0.03)
        self.assertEqual(rate_kinds.TOLERANCES["Z_recovery"], 0.1)
        self.assertEqual(rate_kinds.TOLERANCES["A_cons"], 0.05)
        # the consolidation is judged by every metric the others are
        others = {m for k, ms in rate_kinds.METRICS.items() if k != "consolidation" for m in ms}
        self.assertEqual(others, set(rate_kinds.METRICS["consolidation"]))

    def test_the_rate_keys_follow_the_rate_mode(self):
        fixed = {"cyclic": {"strain_rate": 10.0, "rate_mode": "fixed"}}
        self.assertEqual(rate_kinds.scaled("cyclic", fixed, 0.5), [("cyclic.strain_rate", 5.0)])
        inertial = {"monotonic": {"strain_rate": 10.0, "rate_mode": "inertial",
                                  "target_inertial_number": 1e-4}}
        self.assertEqual(rate_kinds.scaled("monotonic", inertial, 0.5),
                         [("monotonic.target_inertial_number", 5e-5),
                          ("monotonic.strain_rate", 5.0)])
        self.assertEqual(rate_kinds.scaled("consolidation",
                                           {"consolidation": {"max_strain_rate": 1.0}}, 0.5),
                         [("consolidation.max_strain_rate", 0.5)])
        # The liquefied part's 0 is cyclic.strain_rate: its half is half of that rate.
        unset = {"cyclic": {"strain_rate": 10.0, "rate_mode": "fixed",
                            "liquefied_strain_rate": 0.0}}
        self.assertEqual(rate_kinds.scaled("liquefied", unset, 0.5),
                         [("cyclic.liquefied_strain_rate", 5.0)])
        own = {"cyclic": {"strain_rate": 10.0, "rate_mode": "fixed",
                          "liquefied_strain_rate": 2.0}}
        self.assertEqual(rate_kinds.scaled("liquefied", own, 0.5),
                         [("cyclic.liquefied_strain_rate", 1.0)])
        self.assertEqual(rate_kinds.scaled("cyclic", own, 0.5), [("cyclic.strain_rate", 5.0)])
        self.assertNotIn("N_L", rate_kinds.METRICS["liquefied"])
        with self.assertRaisesRegex(rate_kinds.RateError, "no stage kind 'specimen'"):
            rate_kinds.scaled("specimen", fixed, 0.5)
        with self.assertRaisesRegex(rate_kinds.RateError, "positive"):
            rate_kinds.scaled("cyclic", fixed, 0.0)
        with self.assertRaisesRegex(rate_kinds.RateError, "no key 'cyclic.strain_rate'"):
            rate_kinds.scaled("cyclic", {"cyclic": {}}, 0.5)

    def test_link_run_gives_a_new_folder_the_checkpoints_and_stamps_with_their_times(self):
        with tempfile.TemporaryDirectory() as scratch:
            source, dest = os.path.join(scratch, "a"), os.path.join(scratch, "b", "tiny-seed1")
            os.makedirs(os.path.join(source, "params"))
            os.makedirs(os.path.join(source, "tables"))
            for name in ("consolidated.h5", "consolidated.xmf", "events.jsonl",
                         "params/cyclic.json", "tables/a.series.csv", "a.h5.tmp.123"):
                with open(os.path.join(source, name), "w", encoding="utf-8") as f:
                    f.write(name)
                os.utime(os.path.join(source, name), (1e9, 1e9))
            self.assertEqual(rate_kinds.link_run(source, dest), 4)
            self.assertEqual(sorted(os.listdir(dest)), ["consolidated.h5", "consolidated.xmf",
                                                        "events.jsonl", "params"])
            self.assertEqual(os.stat(os.path.join(source, "consolidated.h5")).st_ino,
                             os.stat(os.path.join(dest, "consolidated.h5")).st_ino)
            self.assertEqual(os.path.getmtime(os.path.join(dest, "params", "cyclic.json")), 1e9)
            # a folder with its stamps is left as it is
            os.remove(os.path.join(dest, "consolidated.xmf"))
            self.assertEqual(rate_kinds.link_run(source, dest), 0)
            self.assertFalse(os.path.exists(os.path.join(dest, "consolidated.xmf")))
            with self.assertRaisesRegex(rate_kinds.RateError, "not a run folder"):
                rate_kinds.link_run(os.path.join(scratch, "none"), os.path.join(scratch, "c"))


class FakeTables:
    def __init__(self, hashes, residual=("a", "b")):
        self.hashes, self.residual = hashes, list(residual)

    def state_hash(self, name):
        return self.hashes.get(name)

    def residual_states(self):
        return self.residual

    def has(self, name, suffix="series.csv"):
        return name in self.hashes


class SameInputs(unittest.TestCase):
    def test_each_kind_starts_from_its_own_checkpoints(self):
        t = FakeTables({"consolidated": "h", "recon_a": "r", "recon_b": "s"})
        self.assertEqual(erc.shared_inputs("cyclic", t), ["consolidated"])
        self.assertEqual(erc.shared_inputs("reconsolidation", t), ["a", "b"])
        self.assertEqual(erc.shared_inputs("monotonic", t),
                         ["consolidated", "recon_a", "recon_b"])
        self.assertEqual(erc.shared_inputs("consolidation", t), ["specimen"])

    def test_a_different_input_state_is_refused(self):
        full = FakeTables({"consolidated": "h1", "recon_a": "r", "recon_b": "s"})
        erc.check_same_inputs("cyclic", 3, full, FakeTables({"consolidated": "h1"}))
        with self.assertRaisesRegex(erc.RateCheckError, "seed 3, cyclic: consolidated differs"):
            erc.check_same_inputs("cyclic", 3, full, FakeTables({"consolidated": "h2"}))
        with self.assertRaisesRegex(erc.RateCheckError, "no state hash of recon_b"):
            erc.check_same_inputs("monotonic", 3, full,
                                  FakeTables({"consolidated": "h1", "recon_a": "r"}))


class StampRates(unittest.TestCase):
    def test_the_rates_come_from_the_run_folders_stamp(self):
        with tempfile.TemporaryDirectory() as scratch:
            os.makedirs(os.path.join(scratch, "params"))
            with open(os.path.join(scratch, "params", "cyclic.json"), "w",
                      encoding="utf-8") as f:
                json.dump({"cyclic": {"strain_rate": 2.5}, "numerics": {"seed": 4}}, f)
            self.assertEqual(erc.stamp_rates(scratch, "cyclic"), [("cyclic.strain_rate", 2.5)])
            with self.assertRaisesRegex(erc.RateCheckError, "monotonic.json"):
                erc.stamp_rates(scratch, "monotonic")
            # a key the stamp leaves out has the experiment's default
            with open(os.path.join(scratch, "params", "reconsolidation.json"), "w",
                      encoding="utf-8") as f:
                json.dump({"reconsolidation": {"p_target": 1e5}}, f)
            self.assertEqual(erc.stamp_rates(scratch, "reconsolidation",
                                             {"reconsolidation": {"max_strain_rate": 1.0}}),
                             [("reconsolidation.max_strain_rate", 1.0)])
            with self.assertRaisesRegex(erc.RateCheckError, "no key"):
                erc.stamp_rates(scratch, "reconsolidation")


if __name__ == "__main__":
    unittest.main()
