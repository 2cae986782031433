#!/usr/bin/python3
"""Each stage kind's rate judged on an ensemble (`make ensemble-rate-check`): the ensemble's
seeds paired with the same seeds run again with one stage kind at half its rate.

    ensemble_rate_check.py RUN_FOLDER ... --half KIND=RUNS_ROOT [--half ...] --out FOLDER
                           --config EXPERIMENT.json [--bin build/bin]

RUN_FOLDER: the ensemble's seeds, runs/<exp>-seed<n> (make ensemble). Each --half names a stage
kind (pipeline/make/rate_kinds.py: consolidation, cyclic, reconsolidation, monotonic) and the
runs folder of its ensemble at the scaled rate, whose seed n is RUNS_ROOT/<exp>-seed<n>. Both
runs of a seed must have started the kind's stages from the same checkpoints (equal state
hashes) and differ in its rate keys (their params/ stamps, with the experiment's defaults from
BIN/dem-config --resolve for the keys it leaves out). For every metric the kind is judged
by (rate_kinds.METRICS), the paired differences half − full over the seeds give the median and
its bootstrap 95 % CI (analysis/ensemble.py's median_ci: scipy.stats.bootstrap, percentile
method, fixed random state); the verdict is "passes" where the CI lies within ± the tolerance
(rate_kinds.TOLERANCES), "fails" where it does not or where a seed has the metric at one rate
only (one run reached the phase, the other not), and median_ci's note ("n = 2 < 3: no CI") with
fewer than 3 pairs. Writes into FOLDER:

  rate_check.csv        stage_kind, metric, rate, half_rate, n_seeds, median_diff, ci_low,
                        ci_high, tolerance, verdict, rate_keys, seeds_one_rate_only
  rate_check_pairs.csv  stage_kind, metric, seed, full_rate_value, half_rate_value, diff
  rate_check.md         the table and what it means

rate and half_rate: the value of the kind's first rate key (rate_keys names the keys and their
units; with rate_mode inertial the target inertial number, the strain rate cap scaled alike).
Metrics in seeds.csv's units (cycles; strains, P_s, P_r as fractions; Z; A). Every file is
written to a temporary and renamed. Reads only: it starts no stage.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "pipeline", "make"))
import ensemble  # noqa: E402
import rate_kinds  # noqa: E402
import tables as tb  # noqa: E402
from experiment_stamps import write_if_changed  # noqa: E402
from study import SweepError, resolve_experiment  # noqa: E402

COLUMNS = ["stage_kind", "metric", "rate", "half_rate", "n_seeds", "median_diff", "ci_low",
           "ci_high", "tolerance", "verdict", "rate_keys", "seeds_one_rate_only"]
PAIR_COLUMNS = ["stage_kind", "metric", "seed", "full_rate_value", "half_rate_value", "diff"]


class RateCheckError(Exception):
    pass


# --- Pairs and verdicts ---------------------------------------------------------------------

def number(value):
    """value as a finite float, or None."""
    if value is None or isinstance(value, (str, bool)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def pair_by_seed(full, half):
    """[(seed, full_row, half_row)] by seed; full and half: {seed: row}. Every seed of the
    ensemble needs its run at the scaled rate, and the other way round."""
    missing = sorted(set(full) ^ set(half))
    if missing:
        raise RateCheckError(f"seed(s) {', '.join(map(str, missing))} ran at one rate only: "
                             "pair the same seeds")
    return [(seed, full[seed], half[seed]) for seed in sorted(full)]


def paired_differences(pairs, metric):
    """(differences half − full of the seeds that have the metric at both rates, the seeds that
    have it at one rate only, [(seed, full, half, diff)])."""
    diffs, one_sided, rows = [], [], []
    for seed, full, half in pairs:
        a, b = number(full.get(metric)), number(half.get(metric))
        if a is not None and b is not None:
            diffs.append(b - a)
            rows.append((seed, a, b, b - a))
        elif (a is None) != (b is None):
            one_sided.append(seed)
            rows.append((seed, a, b, None))
    return diffs, one_sided, rows


def rate_verdict(ci_low, ci_high, note, tolerance, one_sided=()):
    """passes | fails | fails: ... at one rate only | the CI's note where it has none."""
    if one_sided:
        return f"fails: seed(s) {', '.join(map(str, one_sided))} have it at one rate only"
    if ci_low is None:
        return note
    return "passes" if -tolerance <= ci_low and ci_high <= tolerance else "fails"


def metric_row(kind, metric, rate, half_rate, keys, pairs):
    """One rate_check.csv row (COLUMNS) and its pair rows."""
    tolerance = rate_kinds.TOLERANCES[metric]
    diffs, one_sided, pair_rows = paired_differences(pairs, metric)
    low, high, note = ensemble.median_ci(diffs)
    row = {"stage_kind": kind, "metric": metric, "rate": rate, "half_rate": half_rate,
           "n_seeds": len(diffs), "median_diff": float(np.median(diffs)) if diffs else None,
           "ci_low": low, "ci_high": high, "tolerance": tolerance,
           "verdict": rate_verdict(low, high, note, tolerance, one_sided),
           "rate_keys": keys, "seeds_one_rate_only": len(one_sided)}
    return row, [[kind, metric, *r] for r in pair_rows]


# --- Reading the runs -----------------------------------------------------------------------

def stamp_rates(folder, kind, defaults=None):
    """[(key, value)] of the kind's rate keys in a run folder's parameter stamp, which holds the
    experiment's sections as written (with the DAG's SETS): a key it lacks has the value of
    `defaults`, the experiment with every default filled in (dem-config --resolve)."""
    group = rate_kinds.kind_of(kind)["group"]
    path = os.path.join(folder, "params", group + ".json")
    try:
        with open(path, encoding="utf-8") as f:
            stamp = json.load(f)
    except (OSError, ValueError) as e:
        raise RateCheckError(f"{path}: {e} (run its DAG first)")
    sections = {}
    for name in set(stamp) | set(defaults or {}):
        default, given = (defaults or {}).get(name), stamp.get(name)
        if isinstance(default, dict) or isinstance(given, dict):
            sections[name] = {**(default if isinstance(default, dict) else {}),
                              **(given if isinstance(given, dict) else {})}
    try:
        keys = rate_kinds.rate_keys(kind, sections)
        return [(key, rate_kinds.value(sections, key)) for key in keys]
    except rate_kinds.RateError as e:
        raise RateCheckError(f"{path}: {e}")


def shared_inputs(kind, tables):
    """The checkpoints the kind's stages start from in a run (rate_kinds.KINDS' inputs)."""
    names = []
    for entry in rate_kinds.kind_of(kind)["inputs"]:
        if entry == rate_kinds.RESIDUAL:
            names += tables.residual_states()
        elif entry == rate_kinds.RECON:
            names += [f"recon_{s}" for s in tables.residual_states()
                      if tables.has(f"recon_{s}")]
        else:
            names.append(entry)
    return names


def check_same_inputs(kind, seed, full, half):
    """Both runs of a seed started the kind's stages from the same checkpoints."""
    for name in shared_inputs(kind, full):
        a, b = full.state_hash(name), half.state_hash(name)
        if a is None or b is None:
            raise RateCheckError(f"seed {seed}, {kind}: no state hash of {name} in both runs")
        if a != b:
            raise RateCheckError(f"seed {seed}, {kind}: {name} differs between the runs (state "
                                 f"hash {a} and {b}): not the same input checkpoint")


def load_tables(folder):
    tables_folder = os.path.join(folder, "tables")
    if not os.path.isdir(tables_folder) or not tb.Tables(tables_folder).states():
        raise RateCheckError(f"{tables_folder} is missing or empty: run make "
                             "ensemble-rate-check (or make figures for the folder)")
    return tb.Tables(tables_folder)


def rates_of(folders, kind, defaults):
    """The kind's rate keys and values, the same in every folder."""
    found = {tuple(stamp_rates(f, kind, defaults)) for f in folders}
    if len(found) != 1:
        raise RateCheckError(f"{kind}: the runs' rates differ from seed to seed: "
                             f"{sorted(found)}")
    return list(found.pop())


def check_kind(kind, full_folders, root, defaults):
    """The rows of one stage kind: its ensemble (full_folders) against the one in root;
    defaults: the resolved experiment, for the rate keys the stamps leave to their default."""
    half_folders = [os.path.join(root, os.path.basename(f.rstrip("/"))) for f in full_folders]
    for folder in half_folders:
        if not os.path.isdir(folder):
            raise RateCheckError(f"{folder}: no run of this seed at the scaled rate (make "
                                 f"ensemble-rate-check RATE_KIND={kind})")
    full_rates = rates_of(full_folders, kind, defaults)
    half_rates = rates_of(half_folders, kind, defaults)
    if [k for k, _ in full_rates] != [k for k, _ in half_rates]:
        raise RateCheckError(f"{kind}: the runs set its rate by other keys "
                             f"({full_rates} and {half_rates})")
    if any(h >= r for (_, r), (_, h) in zip(full_rates, half_rates)):
        raise RateCheckError(f"{kind}: {root}'s rates {half_rates} are not below the "
                             f"ensemble's {full_rates}")
    keys = "; ".join(f"{k} ({rate_kinds.unit(k)})" for k, _ in full_rates)
    full, half = {}, {}
    for full_folder, half_folder in zip(full_folders, half_folders):
        seed = ensemble.seed_of(full_folder)
        if ensemble.seed_of(half_folder) != seed:
            raise RateCheckError(f"{half_folder}: not seed {seed}")
        if seed in full:
            raise RateCheckError("two run folders have the same seed")
        full_tables, half_tables = load_tables(full_folder), load_tables(half_folder)
        check_same_inputs(kind, seed, full_tables, half_tables)
        full[seed] = ensemble.seed_row(full_tables, seed)
        half[seed] = ensemble.seed_row(half_tables, seed)
    pairs = pair_by_seed(full, half)
    rows, pair_rows = [], []
    for metric in rate_kinds.METRICS[kind]:
        row, more = metric_row(kind, metric, full_rates[0][1], half_rates[0][1], keys, pairs)
        rows.append(row)
        pair_rows += more
    return rows, pair_rows


# --- Writing --------------------------------------------------------------------------------

def kind_verdict(rows):
    """A kind passes where every metric it is judged by passes."""
    verdicts = [r["verdict"] for r in rows]
    if all(v == "passes" for v in verdicts):
        return "passes"
    if any(v.startswith("fails") for v in verdicts):
        return "fails"
    return "undecided (metrics without a CI)"


def markdown(rows, seeds):
    kinds = list(dict.fromkeys(r["stage_kind"] for r in rows))
    # The factor the runs scaled the kind's rate by: a half, or another (RATE_FACTOR).
    factors = {round(r["half_rate"] / r["rate"], 9) for r in rows
               if isinstance(r["rate"], (int, float)) and isinstance(r["half_rate"], (int, float))
               and r["rate"]}
    scaled = ("at half its rate" if factors <= {0.5} else
              "with its rate keys scaled by " + ", ".join(f"{f:g}" for f in sorted(factors))
              + " (the rows' half_rate is that rate)")
    lines = ["# Each stage kind's rate on the ensemble", "",
             f"Seeds {', '.join(map(str, seeds))}, each run at the experiment's rates (make "
             f"ensemble) and again with one stage kind {scaled} from the same input "
             "checkpoints (make ensemble-rate-check; `analysis/ensemble_rate_check.py`). Per "
             "metric the kind is judged by: the median over the seeds of the paired "
             "difference half − full and its bootstrap 95 % CI (`scipy.stats.bootstrap`, "
             f"percentile method, {ensemble.RESAMPLES} resamples, random state "
             f"{ensemble.RANDOM_STATE}); **passes** where the CI lies within ± the tolerance, "
             "**fails** where it does not or where a seed has the metric at one rate only, no "
             f"verdict with fewer than {ensemble.MIN_SEEDS_FOR_CI} pairs. Units: cycles (N_L, "
             "cycles_to_a), fractions (strains, P_s, P_r), Z, A.", ""]
    for kind in kinds:
        mine = [r for r in rows if r["stage_kind"] == kind]
        lines.append(f"- **{kind}** ({mine[0]['rate_keys']}: {ensemble.cell(mine[0]['rate'])} "
                     f"→ {ensemble.cell(mine[0]['half_rate'])}): {kind_verdict(mine)}")
    lines += [""] + ensemble.markdown_table(COLUMNS[:10], [[r[c] for c in COLUMNS[:10]]
                                                          for r in rows])
    lines += ["", "The seeds' values at both rates: `rate_check_pairs.csv`."]
    return "\n".join(lines) + "\n"


def run(args):
    halves = []
    for item in args.half:
        kind, equals, root = item.partition("=")
        if not equals or not root:
            raise RateCheckError(f"--half needs KIND=RUNS_ROOT, got '{item}'")
        try:
            rate_kinds.kind_of(kind)
        except rate_kinds.RateError as e:
            raise RateCheckError(f"--half {item}: {e}")
        halves.append((kind, root))
    if len({k for k, _ in halves}) != len(halves):
        raise RateCheckError("--half names a stage kind twice")
    try:
        defaults = resolve_experiment(args.config, args.bin)
    except SweepError as e:
        raise RateCheckError(f"{args.config}: {e}")
    rows, pair_rows = [], []
    for kind, root in halves:
        more, more_pairs = check_kind(kind, args.runs, root, defaults)
        rows += more
        pair_rows += more_pairs
    os.makedirs(args.out, exist_ok=True)
    write_if_changed(os.path.join(args.out, "rate_check.csv"),
                     ensemble.csv_text(COLUMNS, [[r[c] for c in COLUMNS] for r in rows]))
    write_if_changed(os.path.join(args.out, "rate_check_pairs.csv"),
                     ensemble.csv_text(PAIR_COLUMNS, pair_rows))
    seeds = sorted({ensemble.seed_of(f) for f in args.runs})
    write_if_changed(os.path.join(args.out, "rate_check.md"), markdown(rows, seeds))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="the ensemble's seeds, runs/<exp>-seed<n>")
    parser.add_argument("--half", action="append", required=True, metavar="KIND=RUNS_ROOT",
                        help="a stage kind and the runs folder of its ensemble at half the rate")
    parser.add_argument("--out", required=True, help="the folder to write the tables into")
    parser.add_argument("--config", required=True,
                        help="the experiment file (its defaults fill the rate keys a stamp lacks)")
    parser.add_argument("--bin", default=os.path.join(HERE, "..", "build", "bin"),
                        help="the folder of dem-config (default build/bin)")
    args = parser.parse_args()
    try:
        rows = run(args)
    except (RateCheckError, ensemble.EnsembleError) as e:
        print(f"ensemble_rate_check.py: error: {e}", file=sys.stderr)
        return 1
    kinds = list(dict.fromkeys(r["stage_kind"] for r in rows))
    print(f"ensemble_rate_check.py: wrote {os.path.join(args.out, 'rate_check.csv')} "
          f"({', '.join(f'{k}: ' + kind_verdict([r for r in rows if r['stage_kind'] == k]) for k in kinds)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
