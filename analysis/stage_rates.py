#!/usr/bin/env python3
"""The rates of the consolidation, the reconsolidation and the branch shear, each judged by
what it leaves behind.

`make stage-rates EXP=<name>` runs the study experiments/studies/stage-rates.json into
runs/<name>/rate-check/stages/, then this script, which only reads. Each stage kind is run
again from the same input at half its rate (consolidation.max_strain_rate,
reconsolidation.max_strain_rate, or cyclic.strain_rate for the branch a -> b) and once at its
own rate with numerics.dt_factor 5 % larger, a change that should not matter (the chaos floor).
A consolidation's own path is a servo's and says little; what matters is the state it hands on,
so each variant's state is sheared monotonically to 5 % at the experiment's rate and compared
with the same shear from the run folder's own checkpoint (rate_check.curve_error: RMS of the
tau and p' differences on a strain grid over the reference's peak |tau|, the larger of the
two). The branch shear is compared on its own tau and p' path too, and by the shear after its
reconsolidation, and the branch once more at a quarter of its rate, against half of it. A stage
kind's rate has converged where the half-rate error meets the
monotonic line of the fidelity criteria against the floor (rate_check.monotonic_converged).

Written beside the checkpoints: stage_rates.md (the table, in the report) and stage_rates.csv.
"""
import argparse
import csv
import io
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rate_check  # noqa: E402
import rate_ladder  # noqa: E402
import report  # noqa: E402

FOLDER = os.path.join("rate-check", "stages")

# Each stage kind: its stage checkpoint in the run folder and in the study, the knob halved,
# and the monotonic shear that judges it (its reference in the study, then its direction).
KINDS = [
    {"kind": "consolidation (specimen to 100 kPa)", "stage": "consolidated",
     "knob": "consolidation.max_strain_rate", "shear": "mono_cons_pos", "sense": "+",
     "path": False, "quarter": False},
    {"kind": "reconsolidation (from a)", "stage": "recon_a",
     "knob": "reconsolidation.max_strain_rate", "shear": "mono_a_neg", "sense": "−",
     "path": False, "quarter": False},
    {"kind": "branch shear (a to b, then reconsolidated)", "stage": "b",
     "knob": "cyclic.strain_rate", "shear": "mono_b_neg", "sense": "−", "path": True,
     "quarter": True},
]
VARIANTS = ("half_rate", "replica")


def study_checkpoints(kind):
    """Every checkpoint of the study that one stage kind's row reads, by role."""
    names = {"shear": kind["shear"]}
    for v in VARIANTS + (("quarter_rate",) if kind["quarter"] else ()):
        names["shear_" + v] = f"{kind['shear']}_{v}"
        names["stage_" + v] = f"{kind['stage']}_{v}"
    return names


def lineage_cost(bin_dir, checkpoint, out_dir):
    """The checkpoint's series and lineage exported beside the study's checkpoints: the steps and
    the stage wall time (s) of the stage that wrote it, and the series CSV's path."""
    base = os.path.join(out_dir, os.path.splitext(os.path.basename(checkpoint))[0])
    series, lineage = base + ".series.csv", base + ".lineage.json"
    if os.path.dirname(checkpoint) != out_dir:  # a run-folder checkpoint: its own name here
        series, lineage = base + ".run.series.csv", base + ".run.lineage.json"
    subprocess.run([os.path.join(bin_dir, "dem-series"), checkpoint, "--csv", series, "--json",
                    lineage], check=True)
    with open(lineage, encoding="utf-8") as f:
        event = json.load(f)["events"][-1]
    return {"steps": event.get("steps"), "wall_s": event.get("wall_s"), "series": series}


def error_pair(reference, half, replica):
    """The half-rate error and the floor of two curves against a reference."""
    error = rate_check.curve_error(reference, half)["error"]
    floor = rate_check.curve_error(reference, replica)["error"]
    return error, floor


def kind_row(kind, run, out_dir, bin_dir):
    names = study_checkpoints(kind)
    paths = {role: os.path.join(out_dir, n + ".h5") for role, n in names.items()}
    paths["stage"] = os.path.join(run, kind["stage"] + ".h5")
    missing = [p for p in paths.values() if not os.path.exists(p)]
    if missing:
        raise SystemExit(f"stage_rates: {', '.join(missing)} missing: run make stage-rates, "
                         "which runs the study experiments/studies/stage-rates.json, first")
    cost = {role: lineage_cost(bin_dir, p, out_dir) for role, p in paths.items()}
    shear = {role: rate_check.segment_rows(cost[role]["series"], "monotonic")
             for role in cost if role.startswith("shear")}
    error, floor = error_pair(shear["shear"], shear["shear_half_rate"], shear["shear_replica"])
    row = {"kind": kind["kind"], "knob": kind["knob"], "judged_by": f"monotonic {kind['sense']}5 %",
           "shear_error": error, "shear_floor": floor,
           "converged": rate_check.monotonic_converged(error, floor),
           "path_error": None, "path_floor": None,
           "shear_error_quarter": None, "path_error_quarter": None,
           "steps": cost["stage"]["steps"], "stage_s": cost["stage"]["wall_s"],
           "steps_half_rate": cost["stage_half_rate"]["steps"],
           "stage_s_half_rate": cost["stage_half_rate"]["wall_s"]}
    if kind["quarter"]:  # one step further down: a quarter against half the rate
        row["shear_error_quarter"] = rate_check.curve_error(
            shear["shear_half_rate"], shear["shear_quarter_rate"])["error"]
    if kind["path"]:
        # dem-shear --to-strain's segment in the series.
        branch = {role: rate_check.segment_rows(cost[role]["series"], "shear_to")
                  for role in cost if role.startswith("stage")}
        row["path_error"], row["path_floor"] = error_pair(
            branch["stage"], branch["stage_half_rate"], branch["stage_replica"])
        if kind["quarter"]:
            row["path_error_quarter"] = rate_check.curve_error(
                branch["stage_half_rate"], branch["stage_quarter_rate"])["error"]
    return row


def markdown(rows, experiment):
    lines = [
        f"The rates of {experiment}'s consolidation, reconsolidation and branch shear: each "
        "stage again from the same input at half its rate and once at its own rate with "
        "numerics.dt_factor × 1.05 (the chaos floor), each state then sheared monotonically "
        "to 5 % at the experiment's rate, one thread per run. Error: RMS of the τ and p′ "
        "differences of that shear (for the branch also of its own path) against the one from "
        "the run folder's state, over the reference's peak |τ|, the larger of the two. A rate "
        f"has converged where its error is at most {rate_check.MONOTONIC_STEP_TOLERANCE:g} or "
        f"at most {rate_check.MONOTONIC_FLOOR_FACTOR:g} times the floor.",
        "",
        "| stage kind | knob halved | judged by | error at half the rate | chaos floor | "
        "converged | a quarter against half the rate | own path: error, floor (a quarter "
        "against half) | steps (s) | at half the rate: steps (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        path = "" if r["path_error"] is None else \
            f"{r['path_error']:.3f}, {r['path_floor']:.3f}"
        if r["path_error_quarter"] is not None:
            path += f" ({r['path_error_quarter']:.3f})"
        lines.append(
            f"| {r['kind']} | `{r['knob']}` | {r['judged_by']} | {r['shear_error']:.3f} | "
            f"{r['shear_floor']:.3f} | {'yes' if r['converged'] else 'no'} | "
            f"{report.num(r['shear_error_quarter'], '.3f')} | {path} | "
            f"{report.num(r['steps'], ',d')} ({report.num(r['stage_s'], '.0f')}) | "
            f"{report.num(r['steps_half_rate'], ',d')} ({report.num(r['stage_s_half_rate'], '.0f')}) |")
    return "\n".join(lines) + "\n"


def csv_text(rows):
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True, help="run folder (runs/<exp>)")
    ap.add_argument("--bin", required=True, help="folder of the tool executables")
    args = ap.parse_args()
    out_dir = os.path.join(args.run, FOLDER)
    rows = [kind_row(k, args.run, out_dir, args.bin) for k in KINDS]
    text = markdown(rows, os.path.basename(os.path.normpath(args.run)))
    rate_ladder.write_atomically(os.path.join(out_dir, "stage_rates.md"), text)
    rate_ladder.write_atomically(os.path.join(out_dir, "stage_rates.csv"), csv_text(rows))
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
