#!/usr/bin/env python3
"""Parameter sweeps as make DAGs: every combination of a sweep file's values is a branch, and
a stage whose inputs are the same for several branches runs once for all of them.

A sweep file (JSON):
    {
      "experiment": "paper",                  base experiment, experiments/<name>.json
      "description": "...",                   one line for the summary (optional)
      "grid": {"specimen.generation_mu": [0.2, 0.36], "specimen.friction_onset_void_ratio": [0.75]},
      "points": [{"specimen.generation_mu": 0.25}],   single branches besides the grid (optional)
      "set": {"cyclic.cycles": 10},           overrides of every branch (optional)
      "stages": ["specimen", "consolidated", "a"],   the chain each branch runs (optional)
      "choose": {...},                        acceptance criteria of a calibration (optional)
      "figure": "liquefaction_curve"          a figure besides the summary's (optional): CSR
                                              against cycles to liquefaction, with laboratory
                                              data (analysis/liquefaction_curve.py)
    }
The sweep's name is the file's stem; its runs go to RUNS/<name>/. `--experiment NAME` runs the
same sweep on another base experiment (make sweep SWEEP_EXP=NAME), into RUNS/<stem>-<NAME>/. Each stage's checkpoint lives
in a folder named by the overrides that reach it: the specimen's folder by the keys of the
sections the specimen reads (material, numerics, specimen), the consolidation's by those and
the consolidation's, and so on (scripts/experiment_stamps.py GROUPS), so branches that differ
only in a later stage share the earlier checkpoints. A folder's `overrides.json` stamp holds
what its stage depends on and is rewritten only when that changes, so make re-runs exactly the
stages whose inputs changed. With make's LAUNCH=slurm, every stage of sweep.mk runs as a Slurm
job (scripts/launch-stage), named <sweep>/<folder>/<checkpoint>.

    sweep.py makefile SWEEP --runs RUNS --bin BIN --experiments DIR   writes RUNS/<name>/sweep.mk
    sweep.py summary  SWEEP --runs RUNS --bin BIN                     writes the summary table
Standard library only, except the summary's figure (Matplotlib, skipped when missing).
"""
import argparse
import csv
import hashlib
import itertools
import json
import math
import os
import shlex
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from experiment_stamps import GROUPS, write_if_changed  # noqa: E402

# The chain of stages a sweep can run: checkpoint name, stamp group, executable and arguments.
STAGES = {
    "specimen": ("specimen", "dem-specimen", []),
    "consolidated": ("consolidation", "dem-consolidate", ["--section", "consolidation"]),
    "a": ("cyclic", "dem-cyclic", []),
}
CHAIN = list(STAGES)


class SweepError(Exception):
    pass


# Figures a sweep file can ask for besides the summary's, drawn from its summary table.
FIGURES = {"liquefaction_curve"}
REPOSITORY = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def load_sweep(path, experiment=None):
    try:
        with open(path, encoding="utf-8") as f:
            sweep = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SweepError(f"{path}: {e}")
    if not isinstance(sweep, dict):
        raise SweepError(f"{path}: expected a JSON object")
    known = {"experiment", "description", "grid", "points", "set", "stages", "choose", "figure"}
    unknown = sorted(set(sweep) - known)
    if unknown:
        raise SweepError(f"{path}: unknown key(s) {', '.join(unknown)}")
    if not isinstance(sweep.get("experiment"), str):
        raise SweepError(f"{path}: 'experiment' must name an experiment (text)")
    grid = sweep.get("grid", {})
    listed = sweep.get("points", [])
    if not isinstance(grid, dict) or not isinstance(listed, list) or not (grid or listed):
        raise SweepError(f"{path}: 'grid' must map dotted keys to lists of values, or 'points' "
                         "list objects of dotted keys")
    for key, values in grid.items():
        check_key(path, "grid", key)
        if not isinstance(values, list) or not values:
            raise SweepError(f"{path}: grid key '{key}' needs a non-empty list of values")
    for point in listed:
        if not isinstance(point, dict) or not point:
            raise SweepError(f"{path}: every entry of 'points' must be an object of dotted keys")
        for key in point:
            check_key(path, "points", key)
    fixed = sweep.get("set", {})
    if not isinstance(fixed, dict):
        raise SweepError(f"{path}: 'set' must map dotted keys to values")
    stages = sweep.get("stages", CHAIN)
    if stages != CHAIN[: len(stages)] or not stages:
        raise SweepError(f"{path}: 'stages' must be a start of {CHAIN}")
    sweep["stages"] = stages
    sweep["set"] = fixed
    sweep["name"] = os.path.splitext(os.path.basename(path))[0]
    if experiment is not None:
        sweep["experiment"] = experiment
        sweep["name"] += "-" + experiment
    figure = sweep.get("figure")
    if figure is not None:
        if figure not in FIGURES:
            raise SweepError(f"{path}: 'figure' must be one of {', '.join(sorted(FIGURES))}")
        if "cyclic.csr" not in point_keys(sweep) or "a" not in stages:
            raise SweepError(f"{path}: the figure '{figure}' needs cyclic.csr among the varied "
                             "keys and the cyclic stage 'a' in 'stages'")
    return sweep


def check_key(path, where, key):
    if "." not in key or key.split(".")[0] not in sections_read():
        raise SweepError(f"{path}: {where} key '{key}' is not a dotted key of a section")


def sections_read():
    return {section for group in GROUPS.values() for section in group}


def points(sweep):
    """The listed points, then every combination of the grid, each as an ordered list of
    (key, value) overrides."""
    grid = sweep.get("grid", {})
    keys = list(grid)
    combinations = [list(zip(keys, values))
                    for values in itertools.product(*(grid[k] for k in keys))] if grid else []
    return [list(point.items()) for point in sweep.get("points", [])] + combinations


def point_keys(sweep):
    """The dotted keys that vary, in the order they first appear."""
    keys = []
    for point in points(sweep):
        keys += [k for k, _ in point if k not in keys]
    return keys


def value_text(value):
    return json.dumps(value, separators=(",", ":"))


def slug(overrides):
    """Folder name of a set of overrides: readable, and safe as a path and in make."""
    if not overrides:
        return ""
    parts = []
    for key, value in overrides:
        text = value_text(value).replace('"', "")
        # No '=', ':' or ',' in the name: make would read those as assignments or lists.
        parts.append(key.split(".")[-1] + "_" + "".join(c if c.isalnum() or c in "-.+" else "_"
                                                          for c in text))
    name = "__".join(parts)
    if len(name) > 120:
        name = name[:80] + "-" + hashlib.sha256(name.encode()).hexdigest()[:12]
    return name


def stage_plan(sweep, point):
    """For one point: per stage of the chain, its folder (relative to the sweep's), the
    overrides it runs with and the ones its folder is named by."""
    overrides = list(sweep["set"].items()) + point
    plan = []
    folder = ""
    read_before = set()
    for stage in sweep["stages"]:
        group = STAGES[stage][0]
        reads = set(GROUPS[group])
        # The grid keys of sections no earlier stage read name this stage's level of folders.
        own = [(k, v) for k, v in point if k.split(".")[0] in reads - read_before]
        if own:
            folder = os.path.join(folder, slug(own)) if folder else slug(own)
        relevant = [(k, v) for k, v in overrides if k.split(".")[0] in reads]
        plan.append({"stage": stage, "folder": folder, "overrides": relevant, "group": group})
        read_before |= reads
    return plan


def stage_folder(root, step):
    """The folder of one stage of stage_plan() under the sweep's folder `root`."""
    return os.path.join(root, step["folder"]) if step["folder"] else root


def make_command(words):
    """A command line for a make recipe: shell-quoted, with make's '$' doubled."""
    return " ".join(shlex.quote(w).replace("$", "$$") for w in words)


def write_makefile(sweep, runs, bin_dir, experiments):
    name = sweep["name"]
    root = os.path.join(runs, name)
    config = os.path.join(experiments, sweep["experiment"] + ".json")
    try:
        with open(config, encoding="utf-8") as f:
            base = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SweepError(f"{config}: {e}")
    rules = {}
    finals = []
    for point in points(sweep):
        previous = None
        for step in stage_plan(sweep, point):
            folder = stage_folder(root, step)
            target = os.path.join(folder, step["stage"] + ".h5")
            if target not in rules:
                stamp = os.path.join(folder, step["stage"] + ".overrides.json")
                stamp_content = {
                    "sections": {s: base.get(s) for s in GROUPS[step["group"]]},
                    "overrides": {k: v for k, v in step["overrides"]},
                }
                os.makedirs(folder, exist_ok=True)
                write_if_changed(stamp, json.dumps(stamp_content, indent=2, sort_keys=True) + "\n")
                executable = STAGES[step["stage"]][1]
                command = [os.path.join(bin_dir, executable), "--config", config]
                for key, value in step["overrides"]:
                    command += ["--set", f"{key}={value_text(value)}"]
                if previous:
                    command += ["--in", previous]
                command += ["--out", target] + STAGES[step["stage"]][2]
                prerequisites = [stamp, os.path.join(bin_dir, executable)]
                if previous:
                    prerequisites.insert(0, previous)
                rules[target] = (prerequisites, "$(LAUNCH_STAGE)" + make_command(command))
            previous = target
        finals.append(previous)
    launcher = os.path.join(os.path.dirname(os.path.abspath(__file__)), "launch-stage")
    lines = [f"# Generated by scripts/sweep.py from the sweep '{name}'; do not edit.",
             f"SWEEP_TARGETS := {' '.join(finals)}",
             "# LAUNCH=slurm runs every stage as a Slurm job named <sweep>/<folder>/<checkpoint>",
             "# (scripts/launch-stage); LAUNCH=local runs the stage command itself.",
             "LAUNCH ?= local",
             f"SWEEP_ROOT := {root}",
             "LAUNCH_STAGE = $(if $(filter slurm,$(LAUNCH))," + make_command([launcher])
             + f" --job-name {name}/$(patsubst $(SWEEP_ROOT)/%,%,$(basename $@)) -- )",
             "", ".PHONY: sweep-targets", "sweep-targets: $(SWEEP_TARGETS)", ""]
    for target, (prerequisites, command) in rules.items():
        lines += [f"{target}: {' '.join(prerequisites)}", f"\t{command}", ""]
    os.makedirs(root, exist_ok=True)
    write_if_changed(os.path.join(root, "sweep.mk"), "\n".join(lines))
    return os.path.join(root, "sweep.mk")


def last_event(checkpoint):
    """The event that wrote `checkpoint`, from the events.jsonl beside it."""
    log = os.path.join(os.path.dirname(checkpoint), "events.jsonl")
    found = None
    try:
        with open(log, encoding="utf-8") as f:
            for line in f:
                try:
                    event = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if event.get("status") == "ok" and os.path.normpath(event.get("output", "")) \
                        == os.path.normpath(checkpoint):
                    found = event
    except OSError:
        pass
    return found


def inspect(bin_dir, checkpoint):
    result = subprocess.run([os.path.join(bin_dir, "dem-inspect"), checkpoint, "--json"],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise SweepError(f"dem-inspect {checkpoint}: {result.stderr.strip()}")
    return json.loads(result.stdout)


def recovered_reversals(summary):
    """The strains (%) of a cyclic stage's reversals from the half-cycle of its initial
    liquefaction on, up to the first that the strain cap ended: where tau regained the
    amplitude after a zero-stress range. Their spacing shows whether that range keeps
    widening. None when the stage did not liquefy."""
    half = summary.get("half_cycles_to_initial_liquefaction", -1)
    if half is None or half < 0:
        return None
    strains = []
    for reversal in (summary.get("reversals") or [])[half:]:
        if reversal.get("strain_limited"):
            break
        strains.append(100.0 * reversal["strain"])
    return strains


def reversal_text(strains):
    if strains is None:
        return None
    return " ".join(f"{s:+.1f}" for s in strains) if strains else "none"


def within(value, bounds):
    return value is not None and bounds[0] <= value <= bounds[1]


def summarize(sweep, runs, bin_dir):
    name = sweep["name"]
    root = os.path.join(runs, name)
    keys = point_keys(sweep)
    rows = []
    engines = set()
    for point in points(sweep):
        plan = {step["stage"]: step for step in stage_plan(sweep, point)}
        row = {k.split(".")[-1]: v for k, v in point}
        wall = 0.0
        for stage in sweep["stages"]:
            folder = stage_folder(root, plan[stage])
            checkpoint = os.path.join(folder, stage + ".h5")
            event = last_event(checkpoint) if os.path.exists(checkpoint) else None
            row[stage + "_done"] = event is not None
            if event is None:
                continue
            wall += float(event.get("wall_s", 0.0))
            engines.add(event.get("engine_version", "?"))
            summary = event.get("summary", {})
            if stage == "specimen":
                row["e0"] = summary.get("void_ratio")
                row["Z_specimen"] = summary.get("coordination")
            elif stage == "consolidated":
                state = inspect(bin_dir, checkpoint)
                row["e_consolidated"] = state.get("void_ratio")
                row["Z_consolidated"] = state.get("coordination")
                grains = state.get("n_grains") or 0
                row["rattlers_percent"] = (100.0 * state.get("rattlers", 0) / grains
                                           if grains else None)
            elif stage == "a":
                half = summary.get("half_cycles_to_initial_liquefaction", -1)
                row["N_L_cycles"] = half / 2.0 if half is not None and half >= 0 else None
                residual = summary.get("residual_strain")
                row["gamma_a_percent"] = 100.0 * residual if residual is not None else None
                # [a] is set by the cap when the last reversal or the final unloading was.
                reversals = summary.get("reversals") or [{}]
                row["a_at_strain_cap"] = bool(
                    summary.get("final_unloading_stopped_at_strain_limit")
                    or reversals[-1].get("strain_limited"))
                row["strain_limited_half_cycles"] = summary.get("strain_limited_half_cycles")
                row["recovered_reversals_percent"] = reversal_text(recovered_reversals(summary))
        row["stage_wall_s"] = round(wall, 1)
        rows.append(row)
    choose = sweep.get("choose")
    chosen = None
    if choose:
        for row in rows:
            checks = [within(row.get("e0"), choose["e0"]),
                      within(row.get("N_L_cycles"), choose["N_L_cycles"]),
                      within(row.get("gamma_a_percent"), choose["gamma_a_percent"]),
                      row.get("a_at_strain_cap") is False]
            row["meets_criteria"] = all(checks) if row.get("a_done") else None
        target = choose.get("prefer", {})
        candidates = [r for r in rows if r.get("meets_criteria")]

        def distance(row):
            return sum(abs(row[k] - v) / max(abs(v), 1e-12) for k, v in target.items()
                       if row.get(k) is not None)
        if candidates:
            chosen = min(candidates, key=distance)
            chosen["chosen"] = True
    columns = [k.split(".")[-1] for k in keys] + [
        c for c in ["e0", "Z_specimen", "e_consolidated", "Z_consolidated", "rattlers_percent",
                    "N_L_cycles", "gamma_a_percent", "a_at_strain_cap",
                    "strain_limited_half_cycles", "recovered_reversals_percent", "stage_wall_s",
                    "meets_criteria", "chosen"]
        if any(c in r for r in rows)]
    with open(os.path.join(root, "summary.csv.tmp"), "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({c: format_cell(row.get(c)) for c in columns})
    os.replace(os.path.join(root, "summary.csv.tmp"), os.path.join(root, "summary.csv"))
    lines = [f"# Sweep `{name}` of experiment `{sweep['experiment']}`", ""]
    if sweep.get("description"):
        lines += [sweep["description"], ""]
    if choose:
        lines += ["Criteria: e0 in [{}, {}], N_L in [{}, {}] cycles, gamma at [a] in [{}, {}] %, "
                  "[a] reached at tau = 0, not at the strain cap.".format(
                      *choose["e0"], *choose["N_L_cycles"], *choose["gamma_a_percent"]), ""]
    lines += ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = [format_cell(row.get(c)) for c in columns]
        if row.get("chosen"):
            cells = [f"**{c}**" for c in cells]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Units: e dimensionless, Z = 2C/N (grain-grain contacts), rattlers in % of the "
              "grains, N_L = half-cycles to p' < 0.05 p'0 / 2 (empty: no liquefaction), gamma at "
              "[a] in %, recovered reversals: the strains in % at which tau regained the amplitude "
              "after initial liquefaction, up to the first half-cycle the strain cap ended, "
              "wall time in s (stage time summed over the point's stages).",
              "", "Engine version: " + (", ".join(sorted(engines)) or "no stage has run") + "."]
    write_if_changed(os.path.join(root, "summary.md"), "\n".join(lines) + "\n")
    plot(rows, keys, root)
    if sweep.get("figure") == "liquefaction_curve":
        sys.path.insert(0, os.path.join(REPOSITORY, "analysis"))
        import liquefaction_curve
        liquefaction_curve.write_curve(
            root, os.path.join(REPOSITORY, "experiments", "reference", "toyoura_liquefaction.csv"),
            int(sweep["set"].get("cyclic.cycles", 30)))
    return rows, chosen


def format_cell(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return f"{value:.4g}"
    return str(value)


def numeric(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def plot(rows, keys, root):
    """summary.png: each quantity against the first varied key, one line per value of the
    second. Points whose first key is missing or not a number (listed points that vary other
    keys) are in the table only; with none left there is no figure."""
    x_key = keys[0].split(".")[-1]
    rows = [r for r in rows if numeric(r.get(x_key))]
    if not rows:
        return
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    line_key = keys[1].split(".")[-1] if len(keys) > 1 else None
    quantities = [("e0", "e before consolidation"), ("Z_consolidated", "Z after consolidation"),
                  ("N_L_cycles", "cycles to initial liquefaction"),
                  ("gamma_a_percent", "γ at [a] (%)")]
    figure, axes = plt.subplots(1, len(quantities), figsize=(4 * len(quantities), 3.4))
    groups = {}
    for row in rows:
        groups.setdefault(row.get(line_key) if line_key else None, []).append(row)
    for axis, (quantity, label) in zip(axes, quantities):
        for group, members in groups.items():
            members = sorted((r for r in members if r.get(quantity) is not None),
                             key=lambda r: r[x_key])
            if not members:
                continue
            axis.plot([r[x_key] for r in members], [r[quantity] for r in members], "o-",
                      label=f"{line_key} = {group}" if line_key else None)
            for r in members:
                if r.get("chosen"):
                    axis.plot(r[x_key], r[quantity], "*", color="k", markersize=14)
        axis.ticklabel_format(useOffset=False, axis="y")
        axis.set_xlabel(x_key)
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
    if line_key:
        axes[0].legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(os.path.join(root, "summary.png"), dpi=130)
    plt.close(figure)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("command", choices=["makefile", "summary"])
    parser.add_argument("sweep", help="sweep file (JSON)")
    parser.add_argument("--runs", default="runs")
    parser.add_argument("--bin", default="build/bin")
    parser.add_argument("--experiments", default="experiments")
    parser.add_argument("--experiment", help="base experiment instead of the file's")
    args = parser.parse_args()
    try:
        sweep = load_sweep(args.sweep, args.experiment)
        if args.command == "makefile":
            print(write_makefile(sweep, args.runs, args.bin, args.experiments))
        else:
            summarize(sweep, args.runs, args.bin)
            with open(os.path.join(args.runs, sweep["name"], "summary.md"),
                      encoding="utf-8") as f:
                print(f.read())
    except SweepError as e:
        print(f"sweep: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
