#!/usr/bin/env python3
"""Does a liquefied specimen recover its stress, and after how much strain?

`make recovery-check EXP=<name>` runs the study experiments/studies/recovery-check.json, from
runs/<name>/consolidated.h5:
  1. the cyclic stage until initial liquefaction (p' < 0.05 p'0; cyclic.stop_at_liquefaction,
     at most 60 cycles) into recovery-check/liquefied.h5;
  2. from there, constant-volume shear in one direction (away from the strain at liquefaction)
     over a strain travel, at cyclic.strain_rate and at half of it (dem-shear --travel, which
     shears as the cyclic stage does), into recovery-check/shear_rate.h5 and
     shear_half_rate.h5;
then this script, which only reads them, writes recovery-check/recovery_check.md: per rate, the strain travelled from liquefaction
until p' regains 5 %, 50 % and 100 % of p'0 and the coordination Z = 2C/N there, and the
difference between the two rates. A stress-controlled cyclic stage can show cyclic mobility only
when that travel fits within its strain cap, cyclic.max_strain on either side.
"""
import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "pipeline",
                                "make"))
import tables as tb  # noqa: E402
from study import SweepError, resolve_experiment  # noqa: E402

FRACTIONS = (0.05, 0.5, 1.0)


def export_series(command):
    """Runs a reading tool (dem-series); stops with its status."""
    print("recovery_check: " + " ".join(command), flush=True)
    done = subprocess.run(command)
    if done.returncode != 0:
        sys.exit(f"recovery_check: error: {os.path.basename(command[0])} failed "
                 f"(exit {done.returncode})")


def require(path):
    if not os.path.exists(path):
        sys.exit(f"recovery_check: error: {path} is missing: run make recovery-check, which runs "
                 "the study experiments/studies/recovery-check.json first")
    return path


def inspect(bin_dir, path):
    done = subprocess.run([os.path.join(bin_dir, "dem-inspect"), path, "--json"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"recovery_check: error: {done.stderr.strip()}")
    return json.loads(done.stdout)


def shear_rows(bin_dir, checkpoint):
    table = checkpoint[:-3] + ".csv"
    if not os.path.exists(table) or os.path.getmtime(table) < os.path.getmtime(checkpoint):
        export_series([os.path.join(bin_dir, "dem-series"), checkpoint, "--csv", table])
    series = tb.Series(table)
    return series.rows(series.last_segment(prefix="shear"))


def recovery(rows, start_strain, p0):
    """Strain travelled from start_strain until p' first reaches each fraction of p'0 after
    having been below 0.05 p'0, with Z there."""
    out = {}
    strains, pressures, z = rows["strain_zx"], rows["p"], rows["coordination"]
    liquefied = False
    for k in range(len(strains)):
        if pressures[k] < 0.05 * p0:
            liquefied = True
        if not liquefied:
            continue
        for f in FRACTIONS:
            if f not in out and pressures[k] >= f * p0:
                out[f] = (abs(float(strains[k]) - start_strain), float(z[k]))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", required=True, help="runs/<name>, with consolidated.h5")
    parser.add_argument("--config", required=True)
    parser.add_argument("--bin", required=True)
    parser.add_argument("--travel", type=float, default=0.3,
                        help="strain to shear over after liquefaction (fraction)")
    args = parser.parse_args()
    folder = os.path.join(args.run, "recovery-check")
    try:
        resolved = resolve_experiment(args.config, args.bin)
    except SweepError as e:
        sys.exit(f"recovery_check: error: {e}")
    rate = float(resolved["cyclic"]["strain_rate"])
    liquefied = require(os.path.join(folder, "liquefied.h5"))
    state = inspect(args.bin, liquefied)
    half_cycles = None
    with open(os.path.join(folder, "events.jsonl"), encoding="utf-8") as f:
        for line in f:
            event = json.loads(line)
            if event.get("status") == "ok" and \
                    os.path.normpath(event.get("output", "")) == os.path.normpath(liquefied):
                half_cycles = event["summary"].get("half_cycles_to_initial_liquefaction")
    p0 = float(inspect(args.bin, os.path.join(args.run, "consolidated.h5"))["p"])
    if state["p"] >= 0.05 * p0:
        sys.exit("recovery_check: error: the specimen did not liquefy within 60 cycles")
    start = float(state["strain_zx"])
    target = start + (args.travel if start <= 0 else -args.travel)
    results = {}
    for label, name, r in (("rate", "shear_rate", rate), ("half rate", "shear_half_rate", rate / 2)):
        out = require(os.path.join(folder, name + ".h5"))
        results[label] = (r, recovery(shear_rows(args.bin, out), start, p0))
    lines = ["# Stress recovery after liquefaction", "",
             f"From `{args.run}/consolidated.h5` (p'0 = {p0 / 1e3:.1f} kPa) the cyclic stage ran "
             f"to initial liquefaction at γ = {100 * start:+.2f} % (after "
             f"{half_cycles / 2 if half_cycles is not None else '?'} cycles); from there "
             "constant-volume "
             f"shear to γ = {100 * target:+.1f} %. Strain travelled from liquefaction until p' "
             "regains a share of p'0, and Z = 2C/N there:", "",
             "| rate (1/s) | " + " | ".join(f"travel to {f:g} p'0 (%) | Z" for f in FRACTIONS)
             + " |", "|---|" + "---|---|" * len(FRACTIONS)]
    for label, (r, found) in results.items():
        cells = []
        for f in FRACTIONS:
            if f in found:
                cells += [f"{100 * found[f][0]:.2f}", f"{found[f][1]:.2f}"]
            else:
                cells += [f"> {100 * args.travel:g}", ""]
        lines.append(f"| {r:g} | " + " | ".join(cells) + " |")
    cap = float(resolved["cyclic"]["max_strain"])
    full, half = results["rate"][1], results["half rate"][1]
    if 0.05 in full:
        lines += ["", f"The cyclic stage's strain cap allows at most {100 * cap:g} % on either "
                  "side of zero; the travel to 0.05 p'0 at the rate is "
                  f"{100 * full[0.05][0]:.2f} %."]
    if 0.05 in full and 0.05 in half:
        lines.append(f"Halving the rate changes it by {100 * (half[0.05][0] - full[0.05][0]):+.2f} "
                     "points of strain.")
    with open(os.path.join(folder, "recovery_check.md.tmp"), "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(os.path.join(folder, "recovery_check.md.tmp"),
               os.path.join(folder, "recovery_check.md"))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
