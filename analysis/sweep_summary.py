#!/usr/bin/env python3
"""The summary table of a sweep (make sweep, make calibrate), from its finished stages.

Reads the events and checkpoints of every point of a sweep file (pipeline/make/study.py finds
where each point's stages wrote) and writes RUNS/<name>/summary.csv, summary.md (one row per
point: the specimen's e0 and Z, the consolidated state, the cycles to liquefaction, gamma at [a]
and the reversals recovered after liquefaction, the stage time; the point chosen by the file's
criteria in bold) and summary.png, and the liquefaction curve where the file asks for it.

    sweep_summary.py SWEEP [--experiment NAME] --runs RUNS --bin BIN
Reads only: dem-inspect opens the consolidated checkpoints.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPOSITORY = os.path.abspath(os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(REPOSITORY, "pipeline", "make"))
from study import SweepError, load_sweep, point_keys, points, stage_folder, stage_plan  # noqa: E402
from experiment_stamps import write_if_changed  # noqa: E402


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
    parser.add_argument("sweep", help="sweep file (JSON)")
    parser.add_argument("--runs", default="runs")
    parser.add_argument("--bin", default="build/bin")
    parser.add_argument("--experiment", help="base experiment instead of the file's")
    args = parser.parse_args()
    try:
        sweep = load_sweep(args.sweep, args.experiment)
        summarize(sweep, args.runs, args.bin)
        with open(os.path.join(args.runs, sweep["name"], "summary.md"), encoding="utf-8") as f:
            print(f.read())
    except SweepError as e:
        print(f"sweep_summary: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
