#!/usr/bin/env python3
"""What gives the paper's loops at e0 = 0.743: the cyclic stage and the monotonic rate ladder of
one consolidated specimen with a setting of the dashpots or the rate changed.

`make dashpot-diagnostics EXP=<name>` (the specimen at the paper's void ratio:
EXP=paper-lab-void-ratio) runs the study experiments/studies/dashpot-diagnostics.json on
runs/<name>/: from consolidated.h5 the cyclic stage with the shear dashpot off while a contact
slides (material.dashpot_mode 2, into diagnostics/a_dashpot_mode_2.h5), with
beta_n = beta_s = 0.1 (a_beta_0p1.h5) and at 20 1/s (a_rate_20.h5), and the monotonic shear
with dashpot_mode 2 at each rate of RATES to 5 % with a replica of the fastest (its chaos
floor). This script only reads them, beside the experiment's own a.h5 and, where it was run,
its own rate ladder (rate-check/ladder-consolidated-pos/ladder.csv, make rate-ladder). Written to
diagnostics/diagnostics.md (the report includes it):
  per cyclic run: N_L, the reversal strains after the onset that regained tau_amp, the
  half-cycles the strain cap ended after the onset, [a], the recovery medians of Z, P_s and
  P_r (|tau| >= 0.5 tau_amp after the onset), and the dashpots' share of |tau| and p' before
  the onset and after it;
  the ladder with dashpot_mode 2: each rate's error against the next slower one and the chaos
  floor (rate_ladder.ladder_rows), beside the errors of the experiment's own ladder.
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
import rate_ladder  # noqa: E402
import report  # noqa: E402
import tables as tb  # noqa: E402

# (checkpoint under the run folder, what differs from the experiment's cyclic stage)
CYCLIC_RUNS = [("a.h5", "the experiment (Table 1: dashpot_mode 0, β 0.45)"),
               (os.path.join("diagnostics", "a_dashpot_mode_2.h5"),
                "shear dashpot off while sliding (dashpot_mode 2)"),
               (os.path.join("diagnostics", "a_beta_0p1.h5"), "β_n = β_s = 0.1"),
               (os.path.join("diagnostics", "a_rate_20.h5"), "cyclic.strain_rate 20 1/s")]
LADDER_PREFIX = "mono_dashpot_mode_2_"


def series_of(bin_dir, checkpoint, out_dir, kind):
    """The last `kind` segment of a checkpoint's series and the lineage's p'0 (Pa)."""
    stem = os.path.join(out_dir, os.path.basename(checkpoint).replace(".h5", ""))
    subprocess.run([os.path.join(bin_dir, "dem-series"), checkpoint, "--csv",
                    stem + ".series.csv", "--json", stem + ".lineage.json"], check=True)
    with open(stem + ".lineage.json", encoding="utf-8") as f:
        p0 = (json.load(f).get("controller") or {}).get("p0")
    return rate_check.segment_rows(stem + ".series.csv", kind), p0


def capped_after_onset(rows, p0, amplitude):
    """The half-cycles after initial liquefaction that the strain cap ended: reversals with
    |tau| below rate_check.REGAINED_SHARE of tau_amp."""
    liq = report.liquefaction(rows, p0)
    if liq["initial"] is None:
        return 0
    return sum(1 for k in liq["reversals"] if k >= liq["initial"]
               and abs(rows["tau"][k]) < rate_check.REGAINED_SHARE * amplitude)


def viscous_shares(rows, p0):
    """The dashpots' share of |tau| and p' (report.dashpot_share) before the onset and after
    it; after it is None where the run does not liquefy."""
    liq = report.liquefaction(rows, p0)
    n = len(rows["p"])
    onset = liq["initial"] if liq["initial"] is not None else n
    before = np.arange(n) < onset
    return report.dashpot_share(rows, before), report.dashpot_share(rows, ~before)


def cyclic_lines(args, out_dir):
    lines = ["| cyclic stage | N_L (cycles) | reversal strains after the onset (%) | half-cycles "
             "at the cap after it | [a] | recovery medians Z / P_s / P_r (samples) | dashpots' "
             "share of \\|τ\\| / p′ before the onset | after it |",
             "|---|---|---|---|---|---|---|---|"]
    missing = []
    for relative, label in CYCLIC_RUNS:
        checkpoint = os.path.join(args.run, relative)
        if not os.path.exists(checkpoint):
            missing.append(relative)
            continue
        rows, p0 = series_of(args.bin, checkpoint, out_dir, "cyclic")
        p0 = float(p0) if p0 else float(rows["p"][0])
        x = rate_check.cyclic_outcome(rows, p0)
        before, after = viscous_shares(rows, p0)
        onset, reversals, residual, medians = rate_check.outcome_cells(x)
        lines.append(f"| {label} | {onset} | {reversals} | "
                     f"{capped_after_onset(rows, p0, x['amplitude'])} | {residual} | {medians} | "
                     f"{report.share_text(before)} | "
                     f"{report.share_text(after) if x['cycles_to_liquefaction'] else '–'} |")
    return lines, missing


def own_ladder_errors(run):
    """rate (1/s) -> error against the next slower rate of the experiment's own ladder."""
    path = os.path.join(run, tb.ladder_folder("consolidated"), "ladder.csv")
    if not os.path.exists(path):
        return {}
    with open(path, newline="", encoding="utf-8") as f:
        return {float(r["rate_per_s"]): float(r["error_vs_slower"])
                for r in csv.DictReader(f) if r.get("error_vs_slower") not in (None, "", "None")}


def ladder_lines(args, out_dir, rates):
    names = rate_ladder.run_names(rates, LADDER_PREFIX)
    paths = {key: os.path.join(out_dir, name + ".h5") for name, key in names}
    missing = [os.path.relpath(p, args.run) for p in paths.values() if not os.path.exists(p)]
    if missing:
        return [], missing
    curves, costs = {}, {}
    for key, path in paths.items():
        curves[key], _ = series_of(args.bin, path, out_dir, "monotonic")
        with open(path.replace(".h5", ".lineage.json"), encoding="utf-8") as f:
            event = json.load(f)["events"][-1]
        costs[key] = {"steps": event.get("steps"), "wall_s": event.get("wall_s")}
    rows = rate_ladder.ladder_rows(rates, curves, costs)
    own = own_ladder_errors(args.run)
    lines = [f"The monotonic shear after consolidation to +5 % with dashpot_mode 2 at each rate, "
             f"against the next slower one (the chaos floor, from a replica at "
             f"numerics.dt_factor × 1.05: {rows[0]['floor']:.3f}), beside the error of the "
             "experiment's own ladder (dashpot_mode 0, `make rate-ladder`) where it was run:",
             "",
             "| rate (1/s) | p′ at +5 % (kPa) | τ at +5 % (kPa) | error against the next slower "
             "rate | with dashpot_mode 0 | max inertial number |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['rate_per_s']:g} | {r['p_end_kPa']:.2f} | {r['tau_end_kPa']:.2f} | "
                     f"{report.num(r['error_vs_slower'], '.3f')} | "
                     f"{report.num(own.get(r['rate_per_s']), '.3f')} | "
                     f"{report.num(r['max_inertial_number'], '.1e')} |")
    return lines, []


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True, help="run folder (runs/<exp>) with a.h5")
    ap.add_argument("--bin", required=True, help="folder of the tool executables")
    ap.add_argument("--rates", default="10 5 2 1", help="the ladder's rates in 1/s")
    args = ap.parse_args()
    try:
        rates = sorted({float(r) for r in args.rates.replace(",", " ").split()}, reverse=True)
    except ValueError:
        raise SystemExit(f"dashpot_diagnostics: --rates must list numbers, got '{args.rates}'")
    if len(rates) < 2:
        raise SystemExit("dashpot_diagnostics: --rates needs at least two rates")
    out_dir = os.path.join(args.run, "diagnostics")
    if not os.path.isdir(out_dir):
        raise SystemExit(f"dashpot_diagnostics: {out_dir} is missing: run make "
                         "dashpot-diagnostics, which runs experiments/studies/"
                         "dashpot-diagnostics.json first")
    cyclic, missing_cyclic = cyclic_lines(args, out_dir)
    ladder, missing_ladder = ladder_lines(args, out_dir, rates)
    missing = missing_cyclic + missing_ladder
    if missing:
        raise SystemExit(f"dashpot_diagnostics: {', '.join(missing)} missing under {args.run}")
    lines = ["The same consolidated specimen with one setting changed at a time, beside the "
             "experiment's own cyclic stage (CSR, cycles and cap as the experiment's). Diagnostics "
             "only: the published law keeps Table 1's β and Eq 6's shear dashpot while sliding.",
             ""] + cyclic + [""] + ladder
    text = "\n".join(lines) + "\n"
    rate_ladder.write_atomically(os.path.join(out_dir, "diagnostics.md"), text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
