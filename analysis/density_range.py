#!/usr/bin/env python3
"""The material's density range from the sweep experiments/sweeps/density-range.json
(make density-range EXP=<name>): e_max and e_min per seed, their means, and the relative
density D_r = (e_max - e) / (e_max - e_min) that a void ratio has in this law's own terms,
beside Toyoura sand's in the laboratory.

Each point of the sweep is one generated specimen at the generation pressure, held there in
equilibrium: with Table 1's friction acting from the start (mu > 0: the loosest packing,
e_max) or frictionless (the densest, e_min). Reads the specimen events; writes
density-range.csv (columns seed, e_max, e_min) and density-range.md into the sweep's folder.

    density_range.py SWEEP [--experiment NAME] --runs RUNS [--void-ratio E ...]
Reads only.
"""
import argparse
import csv
import os
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "pipeline", "make"))
sys.path.insert(0, HERE)
from study import SweepError, load_sweep, points, stage_folder, stage_plan  # noqa: E402
from sweep_summary import last_event  # noqa: E402
from experiment_stamps import write_if_changed  # noqa: E402

# Toyoura sand's laboratory range, the lot of Verdugo & Ishihara (1996), Soils and Foundations
# 36(2); older lots give 0.973 / 0.609-0.635 (../shared/docs/physics.md section 5).
TOYOURA_E_MAX = 0.977
TOYOURA_E_MIN = 0.597
PAPER_E0 = 0.743


def relative_density(e, e_max, e_min):
    """D_r (fraction) of void ratio e in the range [e_min, e_max]."""
    return (e_max - e) / (e_max - e_min)


def measured(sweep, runs):
    """{seed: {"e_max": e, "e_min": e}} from the finished specimen stages; a point whose stage
    has not run is left out."""
    root = os.path.join(runs, sweep["name"])
    found = {}
    for point in points(sweep):
        values = dict(point)
        seed = int(values.get("numerics.seed", 0))
        loose = float(values.get("specimen.generation_mu", 0.0)) > 0.0
        step = stage_plan(sweep, point)[0]
        checkpoint = os.path.join(stage_folder(root, step), "specimen.h5")
        event = last_event(checkpoint) if os.path.exists(checkpoint) else None
        if event is None:
            continue
        found.setdefault(seed, {})["e_max" if loose else "e_min"] = float(
            event["summary"]["void_ratio"])
    return found


def markdown(rows, void_ratios, engine):
    e_max = statistics.mean(r["e_max"] for r in rows)
    e_min = statistics.mean(r["e_min"] for r in rows)
    lines = ["The material's density range: e_max generated with Table 1's friction (μ 0.36, "
             "μ_r 0.25) from the start, e_min frictionless, both to the generation pressure and "
             "held there in equilibrium.", "",
             "| seed | e_max | e_min |", "|---|---|---|"]
    lines += [f"| {r['seed']} | {r['e_max']:.4f} | {r['e_min']:.4f} |" for r in rows]
    spread = (f" (range {min(r['e_max'] for r in rows):.4f}–{max(r['e_max'] for r in rows):.4f} "
              f"and {min(r['e_min'] for r in rows):.4f}–{max(r['e_min'] for r in rows):.4f})"
              if len(rows) > 1 else "")
    lines += ["", f"Mean over {len(rows)} seed(s): e_max {e_max:.4f}, e_min {e_min:.4f}{spread}.",
              "", "| void ratio | D_r in this law's terms | D_r of Toyoura sand at the same e "
              f"(e_max {TOYOURA_E_MAX}, e_min {TOYOURA_E_MIN}) |", "|---|---|---|"]
    for e in void_ratios:
        lines.append(f"| {e:.4f} | {100 * relative_density(e, e_max, e_min):.0f} % | "
                     f"{100 * relative_density(e, TOYOURA_E_MAX, TOYOURA_E_MIN):.0f} % |")
    e_same = e_max - relative_density(PAPER_E0, TOYOURA_E_MAX, TOYOURA_E_MIN) * (e_max - e_min)
    lines += ["", f"The paper's e₀ = {PAPER_E0} is D_r "
              f"{100 * relative_density(PAPER_E0, TOYOURA_E_MAX, TOYOURA_E_MIN):.0f} % for Toyoura "
              f"sand (Verdugo & Ishihara 1996); the same D_r here is e = {e_same:.3f}.",
              "", f"Engine version: {engine}."]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sweep", help="the sweep file (experiments/sweeps/density-range.json)")
    parser.add_argument("--experiment", help="base experiment instead of the file's")
    parser.add_argument("--runs", default="runs")
    parser.add_argument("--void-ratio", type=float, action="append", default=[],
                        help="a void ratio to give D_r for (repeatable; the paper's e0 always)")
    args = parser.parse_args()
    try:
        sweep = load_sweep(args.sweep, args.experiment)
    except SweepError as e:
        sys.exit(f"density_range: error: {e}")
    found = measured(sweep, args.runs)
    rows = [{"seed": s, **found[s]} for s in sorted(found) if {"e_max", "e_min"} <= set(found[s])]
    if not rows:
        sys.exit("density_range: error: no seed has both its loosest and densest specimen: run "
                 "make density-range first")
    root = os.path.join(args.runs, sweep["name"])
    engines = set()
    for point in points(sweep):
        event = last_event(os.path.join(stage_folder(root, stage_plan(sweep, point)[0]),
                                        "specimen.h5"))
        if event:
            engines.add(event.get("engine_version", "?"))
    with open(os.path.join(root, "density-range.csv.tmp"), "w", newline="",
              encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=["seed", "e_max", "e_min"], lineterminator="\n")
        writer.writeheader()
        for r in rows:
            writer.writerow({"seed": r["seed"], "e_max": f"{r['e_max']:.6f}",
                             "e_min": f"{r['e_min']:.6f}"})
    os.replace(os.path.join(root, "density-range.csv.tmp"), os.path.join(root, "density-range.csv"))
    text = markdown(rows, sorted(set([PAPER_E0] + args.void_ratio)), ", ".join(sorted(engines)))
    write_if_changed(os.path.join(root, "density-range.md"), text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
