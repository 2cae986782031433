#!/usr/bin/python3
"""The cyclic stage's rate before initial liquefaction, judged over seeds: a sweep of the
cyclic stage stopped at initial liquefaction (cyclic.stop_at_liquefaction) over numerics.seed
and cyclic.strain_rate (experiments/sweeps/paper-onset-rates.json), each rate paired by seed
with its half where the sweep has both.

    onset_rate_check.py SWEEP_FOLDER --out FOLDER [--bin build/bin]

SWEEP_FOLDER: runs/<sweep>/, with seed_<n>/strain_rate_<r>/a.h5 (make sweep). N_L, the
cycles to initial liquefaction (p' < 0.05 p'0), of a run stopped there: the cycles at the last
reversal (two reversals a cycle) plus half a cycle times the share of the current half-cycle
done, measured in steps against the previous half-cycle's steps (1 at most). The half-cycle
index alone would resolve 0.5 cycle, the tolerance itself. The paired differences half - full
over the seeds give the median and its bootstrap 95 % CI (analysis/ensemble.py's median_ci),
judged against the tolerance of N_L (pipeline/make/rate_kinds.py, 0.5 cycle) as
analysis/ensemble_rate_check.py judges a stage kind. Writes into FOLDER, each file to a
temporary renamed:

  onset_rates.csv       seed, strain_rate_per_s, N_L, half_cycles, stopped_at_liquefaction,
                        steps, wall_s, threads, engine
  onset_rate_check.csv  rate_check.csv's columns for metric N_L, one row per rate and its half
  onset_rate_check.md   both tables and what they mean

Reads only: it starts no stage. Bad input: one line on stderr and exit status 1.
"""
import argparse
import json
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "pipeline", "make"))
import ensemble  # noqa: E402
import ensemble_rate_check as erc  # noqa: E402
import report  # noqa: E402
from experiment_stamps import write_if_changed  # noqa: E402

RUN_COLUMNS = ["seed", "strain_rate_per_s", "N_L", "half_cycles", "stopped_at_liquefaction",
               "steps", "wall_s", "threads", "engine"]
KIND = "cyclic before the onset"


class OnsetError(Exception):
    pass


# N_L of a stage stopped at initial liquefaction at its end step: the rule of every N_L.
onset_cycles = report.onset_cycles


def last_event(path):
    try:
        with open(path, encoding="utf-8") as f:
            lines = [line for line in f.read().splitlines() if line.strip()]
        return json.loads(lines[-1])
    except (OSError, ValueError, IndexError) as e:
        raise OnsetError(f"{path}: no readable event ({e})")


def end_step(checkpoint, bin_dir):
    done = subprocess.run([os.path.join(bin_dir, "dem-inspect"), checkpoint, "--json"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise OnsetError(f"{checkpoint}: dem-inspect failed: {done.stderr.strip()[-200:]}")
    return int(json.loads(done.stdout)["step"])


def read_run(folder, seed, rate, bin_dir):
    event = last_event(os.path.join(folder, "events.jsonl"))
    summary = event.get("summary") or {}
    if summary.get("control") != "stress" or "reversals" not in summary:
        raise OnsetError(f"{folder}: the last event is not a stress-controlled cyclic stage")
    stopped = bool(summary.get("stopped_at_liquefaction"))
    steps = [int(r["step"]) for r in summary["reversals"]]
    n_l = onset_cycles(steps, end_step(os.path.join(folder, "a.h5"), bin_dir)) if stopped else None
    return {"seed": seed, "strain_rate_per_s": rate, "N_L": n_l,
            "half_cycles": summary.get("half_cycles_to_initial_liquefaction"),
            "stopped_at_liquefaction": stopped, "steps": event.get("steps"),
            "wall_s": event.get("wall_s"), "threads": event.get("threads"),
            "engine": event.get("engine_version")}


def read_sweep(root, bin_dir):
    """{rate: {seed: run row}} of every finished run (an a.h5 and its events) under root."""
    runs = {}
    for seed_dir in sorted(os.listdir(root)) if os.path.isdir(root) else []:
        m = re.fullmatch(r"seed_(\d+)", seed_dir)
        if not m:
            continue
        for rate_dir in sorted(os.listdir(os.path.join(root, seed_dir))):
            r = re.fullmatch(r"strain_rate_([0-9.eE+-]+)", rate_dir)
            folder = os.path.join(root, seed_dir, rate_dir)
            if not r or not os.path.exists(os.path.join(folder, "a.h5")):
                continue
            rate = float(r.group(1))
            runs.setdefault(rate, {})[int(m.group(1))] = read_run(folder, int(m.group(1)), rate,
                                                                  bin_dir)
    if not runs:
        raise OnsetError(f"{root}: no finished seed_<n>/strain_rate_<r>/a.h5 (run make sweep)")
    return runs


def check_rows(runs):
    """rate_check.csv rows for N_L: each rate against its half, over the seeds run at both."""
    rows = []
    for rate in sorted(runs, reverse=True):
        if rate / 2 not in runs:
            continue
        full, half = runs[rate], runs[rate / 2]
        seeds = sorted(set(full) & set(half))
        pairs = [(s, full[s], half[s]) for s in seeds]
        row, _ = erc.metric_row(KIND, "N_L", rate, rate / 2, "cyclic.strain_rate (1/s)", pairs)
        rows.append(row)
    return rows


def run_table(runs):
    """onset_rates.csv's rows (RUN_COLUMNS), the fastest rate first, each by seed."""
    return [[runs[rate][seed][c] for c in RUN_COLUMNS]
            for rate in sorted(runs, reverse=True) for seed in sorted(runs[rate])]


def markdown(runs, rows):
    lines = ["# The cyclic stage's rate before initial liquefaction", "",
             "Each seed's cyclic stage stopped at initial liquefaction (p′ < 0.05 p′₀), at each "
             "rate (`analysis/onset_rate_check.py`). N_L: the cycles at the last reversal plus "
             "half a cycle times the share of the current half-cycle done (steps, against the "
             "previous half-cycle's). Stage time `wall_s` on the threads named (several stages "
             "shared the cores).", "",
             *ensemble.markdown_table(RUN_COLUMNS, run_table(runs)),
             "", "## Each rate against its half, paired by seed", "",
             "The median over the seeds of N_L(half) − N_L(rate), its bootstrap 95 % CI "
             "(`scipy.stats.bootstrap`, as `summary.csv`'s) and the verdict against the "
             "tolerance of 0.5 cycle: `passes` where the CI lies within ± 0.5.", "",
             *ensemble.markdown_table(erc.COLUMNS, [[r[c] for c in erc.COLUMNS] for r in rows]),
             ""]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep", help="the sweep's folder, runs/<sweep>/")
    ap.add_argument("--out", required=True, help="folder of the tables")
    ap.add_argument("--bin", default="build/bin", help="folder of dem-inspect")
    args = ap.parse_args()
    try:
        runs = read_sweep(args.sweep, args.bin)
        rows = check_rows(runs)
        os.makedirs(args.out, exist_ok=True)
        write_if_changed(os.path.join(args.out, "onset_rates.csv"),
                         ensemble.csv_text(RUN_COLUMNS, run_table(runs)))
        write_if_changed(os.path.join(args.out, "onset_rate_check.csv"),
                         ensemble.csv_text(erc.COLUMNS, [[r[c] for c in erc.COLUMNS]
                                                         for r in rows]))
        write_if_changed(os.path.join(args.out, "onset_rate_check.md"), markdown(runs, rows))
    except (OnsetError, OSError, ValueError, KeyError) as e:
        print(f"onset_rate_check: error: {e}", file=sys.stderr)
        return 1
    print(f"onset_rate_check.py: wrote {args.out} ({sum(len(v) for v in runs.values())} runs, "
          f"{len(rows)} rate pairs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
