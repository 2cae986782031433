#!/usr/bin/env python3
"""Monotonic rate ladder: which loading rate has converged, and what it costs.

`make rate-ladder EXP=<name>` runs the study experiments/studies/rate-ladder.json: the
experiment's consolidated specimen (runs/<name>/consolidated.h5) sheared monotonically in the
positive direction to a common strain (LADDER_STRAIN, default 5 %) at each rate of a ladder
(RATES, default 10 5 2 1 1/s), and once more at the fastest rate with numerics.dt_factor 5 %
larger, a change that should not matter: its difference is the chaos floor. Each point is a make
target (runs/<name>/rate-check/ladder-consolidated-pos/mono_<rate>.h5), one thread each;
LADDER_FROM and LADDER_SENSE start it from another checkpoint of the run folder (recon_a: the
shear after reconsolidation) or shear it the other way (neg). This script then only
reads them. Each rate is compared
with the next slower one on a strain grid (rate_check.curve_error: RMS of the tau and p'
differences over the slower run's peak |tau|, the larger of the two). A rate is converged as far
as the ladder can tell when that error lies within the floor. Written: ladder.md and ladder.csv
beside the checkpoints, with each run's steps and stage time (from the checkpoint's own
lineage), largest inertial number and the state at the common strain.
"""
import argparse
import csv
import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rate_check  # noqa: E402
import report  # noqa: E402
import tables as tb  # noqa: E402


def rate_name(rate):
    return f"{rate:g}".replace(".", "p")


def run_names(rates, prefix="mono_"):
    """(checkpoint name, key) of every run of the ladder: one per rate (fastest first), then
    the replica of the fastest, as experiments/studies/rate-ladder.json names them (another
    prefix: the ladder of dashpot-diagnostics.json)."""
    return [(f"{prefix}{rate_name(r)}", r) for r in rates] + \
        [(f"{prefix}{rate_name(rates[0])}_replica", "replica")]


def ladder_rows(rates, curves, costs):
    """One row per rate, fastest first: the error against the next slower rate (None for the
    slowest) and the run's cost; `curves` and `costs` are keyed by rate, plus "replica"."""
    floor = rate_check.curve_error(curves[rates[0]], curves["replica"])["error"]
    rows = []
    for i, rate in enumerate(rates):
        c = curves[rate]
        row = {"rate_per_s": rate, "steps": costs[rate].get("steps"),
               "stage_s": costs[rate].get("wall_s"),
               "max_inertial_number": float(np.nanmax(c["inertial_number"]))
               if "inertial_number" in c else None,
               "strain_end": float(abs(c["strain_zx"][-1] - c["strain_zx"][0])),
               "p_end_kPa": float(c["p"][-1]) * report.KPA,
               "tau_end_kPa": float(c["tau"][-1]) * report.KPA,
               "error_vs_slower": None, "floor": floor, "within_floor": None,
               "converged": None}
        if i + 1 < len(rates):
            error = rate_check.curve_error(curves[rates[i + 1]], c)["error"]
            row["error_vs_slower"] = error
            row["within_floor"] = error <= floor
            row["converged"] = rate_check.monotonic_converged(error, floor)
        rows.append(row)
    return rows


def other_strains(rows, strain, tolerance=2e-3):
    """The rates whose run ended away from the ladder's strain: a checkpoint left by a ladder
    with another LADDER_STRAIN, which would be compared over a different range."""
    return [r["rate_per_s"] for r in rows if abs(r["strain_end"] - strain) > tolerance]


def markdown(rows, strain, source, sense="pos"):
    after = "reconsolidation" if "recon" in os.path.basename(source) else "consolidation"
    lines = [
        f"The monotonic shear after {after} (`{source}`) to γ = {'+' if sense == 'pos' else '−'}"
        f"{100 * strain:g} % at each "
        "rate of the ladder, one thread per run; each rate compared with the next slower one "
        "(RMS of the τ and p′ differences on a strain grid over the slower run's peak |τ|, the "
        "larger of the two), and the fastest with a replica at numerics.dt_factor × 1.05 "
        f"(the chaos floor: {rows[0]['floor']:.3f}). A rate has converged where its error is at "
        f"most {rate_check.MONOTONIC_STEP_TOLERANCE:g} or at most "
        f"{rate_check.MONOTONIC_FLOOR_FACTOR:g} times the floor.",
        "",
        "| rate (1/s) | steps | stage time (s) | max inertial number | p′ at the end (kPa) | "
        "τ at the end (kPa) | error against the next slower rate | within the floor | "
        "converged |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    def mark(value):
        return "" if value is None else ("yes" if value else "no")
    for r in rows:
        lines.append(
            f"| {r['rate_per_s']:g} | {report.num(r['steps'], ',d')} | "
            f"{report.num(r['stage_s'], '.0f')} | {report.num(r['max_inertial_number'], '.1e')} | "
            f"{r['p_end_kPa']:.1f} | {r['tau_end_kPa']:.1f} | "
            f"{report.num(r['error_vs_slower'], '.3f')} | {mark(r['within_floor'])} | "
            f"{mark(r['converged'])} |")
    within = [r for r in rows if r["within_floor"]]
    settled = [r for r in rows if r["converged"]]
    lines += ["", (f"The fastest rate within the floor: {within[0]['rate_per_s']:g} 1/s. "
                   if within else "No rate of the ladder is within the floor of the next slower "
                   "one. ")
              + (f"The fastest converged rate: {settled[0]['rate_per_s']:g} 1/s."
                 if settled else "No rate has converged: the converged rate lies below the "
                 "slowest rate measured.")]
    return "\n".join(lines) + "\n"


def write_atomically(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True, help="run folder (runs/<exp>) with consolidated.h5")
    ap.add_argument("--bin", required=True, help="folder of the tool executables")
    ap.add_argument("--rates", default="10 5 2 1", help="shear rates in 1/s (default: 10 5 2 1)")
    ap.add_argument("--strain", type=float, default=0.05, help="common strain (default 0.05)")
    ap.add_argument("--from", dest="start", default="consolidated",
                    help="the run folder's checkpoint the ladder starts from (default "
                    "consolidated; recon_a: after the reconsolidation of [a]), make's LADDER_FROM")
    ap.add_argument("--sense", choices=tb.LADDER_SENSES, default="pos",
                    help="the shear's direction (default pos), make's LADDER_SENSE")
    args = ap.parse_args()

    try:
        rates = sorted({float(r) for r in args.rates.replace(",", " ").split()}, reverse=True)
    except ValueError:
        raise SystemExit(f"rate_ladder: --rates must list numbers, got '{args.rates}'")
    if len(rates) < 2 or rates[-1] <= 0 or not 0 < args.strain <= 0.5:
        raise SystemExit("rate_ladder: needs at least two positive rates and 0 < --strain <= 0.5")
    source = os.path.join(args.run, args.start + ".h5")
    out_dir = os.path.join(args.run, tb.ladder_folder(args.start, args.sense))
    names = run_names(rates)
    missing = [n for n, _ in names if not os.path.exists(os.path.join(out_dir, n + ".h5"))]
    if missing:
        raise SystemExit(f"rate_ladder: {', '.join(missing)} missing in {out_dir}: run make "
                         f"rate-ladder LADDER_FROM={args.start} LADDER_SENSE={args.sense}, which "
                         "runs the study experiments/studies/rate-ladder.json, first")

    curves, costs = {}, {}
    for name, key in names:
        checkpoint = os.path.join(out_dir, name + ".h5")
        series = os.path.join(out_dir, name + ".series.csv")
        lineage = os.path.join(out_dir, name + ".lineage.json")
        subprocess.run([os.path.join(args.bin, "dem-series"), checkpoint, "--csv", series,
                        "--json", lineage], check=True)
        curves[key] = rate_check.segment_rows(series, "monotonic")
        with open(lineage, encoding="utf-8") as f:
            event = json.load(f)["events"][-1]  # the stage that wrote the checkpoint
        costs[key] = {"steps": event.get("steps"), "wall_s": event.get("wall_s")}
    rows = ladder_rows(rates, curves, costs)
    stale = other_strains(rows, args.strain)
    if stale:
        raise SystemExit(f"rate_ladder: the runs at {', '.join(f'{r:g}' for r in stale)} 1/s in "
                         f"{out_dir} end away from --strain {args.strain:g}: remove them, or "
                         "ask for the strain they were made with")
    text = markdown(rows, args.strain, os.path.relpath(source, args.run), args.sense)
    write_atomically(os.path.join(out_dir, "ladder.md"), text)
    with open(os.path.join(out_dir, "ladder.csv.tmp"), "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    os.replace(os.path.join(out_dir, "ladder.csv.tmp"), os.path.join(out_dir, "ladder.csv"))
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
