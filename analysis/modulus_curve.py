#!/usr/bin/env python3
"""Modulus-reduction and damping curves from strain-controlled cycles (make modulus-curve).

Every amplitude of the experiment's modulus.strain_amplitudes is one branch from the same
consolidated checkpoint: dem-cyclic with cyclic.control "strain", modulus.cycles measured loops
and the strain rate 4 gamma_a / T, so that every amplitude is cycled with the same period T
(modulus.cycle_period_s; 0 puts the largest amplitude at cyclic.strain_rate).

The amplitudes run as the study experiments/studies/modulus-curve.json (make modulus-curve:
one make target per amplitude, OUT/gamma_<a>.h5). This script only reads them:

    modulus_curve.py --config EXP.json --out OUT --bin BIN
        reads the stages' events (OUT/events.jsonl) and writes OUT/modulus_damping.csv, the
        Hardin-Drnevich fit and the checks (OUT/modulus_curve.md) and the figure
        (OUT/modulus_curve.png, with Matplotlib)

The curve is each amplitude's first measured cycle (after the first quarter), before the pore
pressure has built up over further cycles at constant volume, and G_max is its secant modulus at
the smallest amplitude; the CSV has every cycle. The reference curves beside it:
Darendeli (2001), an empirical fit to resonant-column and torsional-shear tests, evaluated
for a clean sand (PI = 0, OCR = 1) at the specimen's p'0, 1 Hz and 10 cycles; and, for G_max,
Kokusho's (1980) formula for Toyoura sand as compiled by Ishihara (1996).
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "pipeline",
                                "make"))
from experiment_stamps import write_if_changed  # noqa: E402
from study import SweepError, modulus_points, resolve_experiment  # noqa: E402

CSV_COLUMNS = ["strain_amplitude", "cycle", "G_Pa", "G_over_Gmax", "damping_ratio",
               "pore_pressure_ratio", "tau_drift_Pa", "strain_rate_per_s", "period_s"]
# G/G_max of the two smallest amplitudes may differ by this much for G_max to count as elastic.
ELASTIC_TOLERANCE = 0.02


class ModulusError(Exception):
    pass


def resolve(config, bin_dir):
    """The experiment with every default filled in (dem-config --resolve)."""
    try:
        return resolve_experiment(config, bin_dir)
    except SweepError as e:
        raise ModulusError(str(e))


def plan(resolved):
    """Per amplitude: its name, strain rate (1/s) and period (s), as the study
    experiments/studies/modulus-curve.json runs them (pipeline/make/study.py)."""
    return modulus_points(resolved)


def last_events(out):
    """The last successful event of each output checkpoint in OUT/events.jsonl."""
    events = {}
    path = os.path.join(out, "events.jsonl")
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                event = json.loads(line)
                if event.get("status") == "ok":
                    events[os.path.basename(event.get("output", ""))] = event
    except OSError as e:
        raise ModulusError(f"{path}: {e} (run the amplitudes first: make modulus-curve)")
    return events


def engine_versions(branches, events):
    return sorted({events[b["name"] + ".h5"].get("engine_version", "?") for b in branches
                   if b["name"] + ".h5" in events})


def measured_rows(branches, events):
    rows = []
    for branch in branches:
        event = events.get(branch["name"] + ".h5")
        if event is None:
            raise ModulusError(f"no finished stage for {branch['name']}.h5 in events.jsonl")
        loops = event.get("summary", {}).get("loops", [])
        if not loops:
            raise ModulusError(f"{branch['name']}.h5: its stage measured no loop")
        for loop in loops:
            rows.append({"strain_amplitude": branch["amplitude"], "cycle": loop["cycle"],
                         "G_Pa": loop["G_Pa"], "damping_ratio": loop["damping_ratio"],
                         "pore_pressure_ratio": loop["pore_pressure_ratio"],
                         "tau_drift_Pa": loop["tau_drift_Pa"], "strain_rate_per_s": branch["rate"],
                         "period_s": branch["period"], "p0_Pa": loop["p_end_Pa"] /
                         (1 - loop["pore_pressure_ratio"])})
    return rows


def hardin_drnevich_reference_strain(amplitudes, ratios):
    """gamma_r of G/G_max = 1 / (1 + gamma / gamma_r), least squares in log(G/G_max), by a
    golden-section search over log(gamma_r)."""
    def cost(log_ref):
        ref = math.exp(log_ref)
        return sum((math.log(max(r, 1e-12)) + math.log1p(a / ref)) ** 2
                   for a, r in zip(amplitudes, ratios))
    lo, hi = math.log(1e-7), math.log(1.0)
    golden = (math.sqrt(5) - 1) / 2
    for _ in range(200):
        m1, m2 = hi - golden * (hi - lo), lo + golden * (hi - lo)
        if cost(m1) < cost(m2):
            hi = m2
        else:
            lo = m1
    return math.exp(0.5 * (lo + hi))


def darendeli_clean_sand(strains, p_kpa, frequency_hz=1.0, cycles=10):
    """Darendeli (2001) modified hyperbolic model for PI = 0, OCR = 1 at mean stress p (kPa):
    G/G_max and damping ratio (fractions) at the given single-amplitude strains."""
    p_atm = p_kpa / 101.325
    reference = 0.0352 * p_atm ** 0.3483 / 100
    curvature = 0.9190
    damping_min = 0.8005 * p_atm ** -0.2889 * (1 + 0.2919 * math.log(frequency_hz))  # %
    c1 = -1.1143 * curvature ** 2 + 1.8618 * curvature + 0.2523
    c2 = 0.0805 * curvature ** 2 - 0.0710 * curvature - 0.0095
    c3 = -0.0005 * curvature ** 2 + 0.0002 * curvature + 0.0003
    b = 0.6329 - 0.00566 * math.log(cycles)
    out = []
    for strain in strains:
        ratio = 1 / (1 + (strain / reference) ** curvature)
        g, r = strain * 100, reference * 100  # the damping polynomial is in percent strain
        masing_1 = (100 / math.pi) * (4 * (g - r * math.log((g + r) / r)) / (g * g / (g + r)) - 2)
        masing = c1 * masing_1 + c2 * masing_1 ** 2 + c3 * masing_1 ** 3
        out.append((ratio, (damping_min + b * ratio ** 0.1 * masing) / 100))
    return out, reference


def kokusho_toyoura_gmax_pa(void_ratio, p_pa):
    """G_max of Toyoura sand, Kokusho (1980) as compiled by Ishihara (1996):
    8400 (2.17 - e)^2 / (1 + e) p'^0.5, G and p' in kPa."""
    return 1e3 * 8400 * (2.17 - void_ratio) ** 2 / (1 + void_ratio) * math.sqrt(p_pa / 1e3)


def consolidated_void_ratio(run, bin_dir):
    path = os.path.join(run, "consolidated.h5")
    done = subprocess.run([os.path.join(bin_dir, "dem-inspect"), path, "--json"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        return None
    return json.loads(done.stdout).get("void_ratio")


def monotone(values, decreasing):
    pairs = zip(values, values[1:])
    return all(b <= a for a, b in pairs) if decreasing else all(b >= a for a, b in pairs)


def damping_rises_past_elastic(ratios, damping):
    """Damping rises with amplitude from the largest elastic amplitude (G/G_max within
    ELASTIC_TOLERANCE of 1) on, and every elastic amplitude's damping lies below the first
    inelastic one's. Within the elastic range the damping is the small-strain one, the same
    at every amplitude up to the specimen's scatter, so its order there is not a check."""
    elastic = [k for k, r in enumerate(ratios) if abs(r - 1) <= ELASTIC_TOLERANCE]
    last = elastic[-1] if elastic else 0
    above = damping[last + 1:]
    return monotone(damping[last:], False) and (not above or max(damping[:last + 1]) < above[0])


def write_summary(args):
    resolved = resolve(args.config, args.bin)
    branches = plan(resolved)
    events = last_events(args.out)
    rows = measured_rows(branches, events)
    first = {}
    for row in rows:
        first.setdefault(row["strain_amplitude"], row)
    amplitudes = sorted(first)
    gmax = first[amplitudes[0]]["G_Pa"]
    if not gmax > 0:
        raise ModulusError(f"the smallest amplitude's modulus is {gmax} Pa, not positive")
    for row in rows:
        row["G_over_Gmax"] = row["G_Pa"] / gmax
    tmp = os.path.join(args.out, "modulus_damping.csv.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(CSV_COLUMNS)
        for row in rows:
            writer.writerow([repr(row[c]) if isinstance(row[c], float) else row[c]
                             for c in CSV_COLUMNS])
    os.replace(tmp, os.path.join(args.out, "modulus_damping.csv"))

    ratios = [first[a]["G_over_Gmax"] for a in amplitudes]
    damping = [first[a]["damping_ratio"] for a in amplitudes]
    pore = [first[a]["pore_pressure_ratio"] for a in amplitudes]
    elastic_change = abs(ratios[1] - 1)
    reference = hardin_drnevich_reference_strain(amplitudes, ratios)
    x = [1 - r for r in ratios]
    h_max = sum(h * xi for h, xi in zip(damping, x)) / max(sum(xi * xi for xi in x), 1e-30)
    p0 = first[amplitudes[0]]["p0_Pa"]
    void_ratio = consolidated_void_ratio(args.run, args.bin) if args.run else None
    lab, lab_reference = darendeli_clean_sand(amplitudes, p0 / 1e3)
    checks = [
        ("G_max is elastic: G/G_max at the second amplitude within "
         f"{100 * ELASTIC_TOLERANCE:.0f} % of 1", elastic_change <= ELASTIC_TOLERANCE,
         f"{ratios[1]:.4f}"),
        ("G/G_max falls monotonically with amplitude", monotone(ratios, True),
         ", ".join(f"{r:.3f}" for r in ratios)),
        ("the damping ratio rises monotonically with amplitude beyond the elastic ones "
         f"(G/G_max within {100 * ELASTIC_TOLERANCE:.0f} % of 1)",
         damping_rises_past_elastic(ratios, damping),
         ", ".join(f"{h:.4f}" for h in damping)),
        ("the pore pressure ratio rises monotonically with amplitude", monotone(pore, False),
         ", ".join(f"{u:.4f}" for u in pore)),
    ]
    for text, ok, values in checks:
        if not ok:
            print(f"modulus_curve: warning: {text} does not hold ({values})", file=sys.stderr)

    lines = [f"# Modulus reduction and damping: {resolved['name']}", "",
             f"Strain-controlled cycles at constant volume from `{args.run}/consolidated.h5` "
             f"(p'0 = {p0 / 1e3:.1f} kPa"
             + (f", e = {void_ratio:.4f}" if void_ratio is not None else "")
             + f"), {resolved['modulus']['cycles']} cycles per amplitude, every cycle "
             f"{branches[0]['period'] * 1e3:.3g} ms long; the curve is each amplitude's first cycle.", "",
             "| γ_a | G (MPa) | G/G_max | h | 1 − p'/p'0 | Darendeli (2001) G/G_max | "
             "Darendeli h |", "|---|---|---|---|---|---|---|"]
    for a, (lab_ratio, lab_h) in zip(amplitudes, lab):
        row = first[a]
        lines.append(f"| {a:.2e} | {row['G_Pa'] / 1e6:.2f} | {row['G_over_Gmax']:.3f} | "
                     f"{row['damping_ratio']:.4f} | {row['pore_pressure_ratio']:.4f} | "
                     f"{lab_ratio:.3f} | {lab_h:.4f} |")
    lines += ["", f"- G_max = {gmax / 1e6:.2f} MPa (the smallest amplitude, {amplitudes[0]:.1e})."]
    if void_ratio is not None:
        toyoura = kokusho_toyoura_gmax_pa(void_ratio, p0)
        lines.append(f"- Toyoura sand at the same e and p'0, Kokusho (1980): G_max = "
                     f"{toyoura / 1e6:.1f} MPa, {toyoura / gmax:.1f} times the specimen's.")
    lines += [f"- Hardin–Drnevich fit G/G_max = 1 / (1 + γ/γ_r): γ_r = {reference:.3e}; "
              f"Darendeli's clean sand at this p'0: γ_r = {lab_reference:.3e}.",
              f"- Damping as h = h_max (1 − G/G_max): h_max = {h_max:.3f}.", "", "Checks:", ""]
    lines += [f"- {text}: {'holds' if ok else 'does not hold'} ({values})"
              for text, ok, values in checks]
    lines += ["", "References: Darendeli, M. B. (2001), Development of a new family of normalized "
              "modulus reduction and material damping curves, PhD thesis, University of Texas "
              "at Austin (the model's equations, evaluated for PI = 0, OCR = 1, 1 Hz, "
              "10 cycles). Kokusho, T. (1980), Cyclic triaxial test of dynamic soil properties "
              "for wide strain range, Soils and Foundations 20(2), 45–60, as compiled in "
              "Ishihara, K. (1996), Soil Behaviour in Earthquake Geotechnics, Oxford.", "",
              "Engine version: " + ", ".join(engine_versions(branches, events)) + ".", ""]
    write_if_changed(os.path.join(args.out, "modulus_curve.md"), "\n".join(lines))
    plot(args.out, resolved["name"], amplitudes, ratios, damping, rows, reference, p0)
    print(f"modulus_curve: {os.path.join(args.out, 'modulus_damping.csv')} "
          f"({len(rows)} cycles, {len(amplitudes)} amplitudes), G_max {gmax / 1e6:.2f} MPa, "
          f"gamma_r {reference:.2e}")


def plot(out, name, amplitudes, ratios, damping, rows, reference, p0):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("modulus_curve: Matplotlib missing, no figure", file=sys.stderr)
        return
    strains = [10 ** (-6 + 4.5 * k / 200) for k in range(201)]
    lab, _ = darendeli_clean_sand(strains, p0 / 1e3)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    gmax = rows[0]["G_Pa"] / rows[0]["G_over_Gmax"]
    left.plot([r["strain_amplitude"] for r in rows], [r["G_Pa"] / gmax for r in rows], ".",
              color="0.6", label="DEM, every cycle")
    left.plot(amplitudes, ratios, "o-", color="C0", label="DEM, first cycle")
    left.plot(strains, [1 / (1 + s / reference) for s in strains], "--", color="C0",
              label=f"Hardin–Drnevich, γ_r = {reference:.1e}")
    left.plot(strains, [g for g, _ in lab], "-", color="C3",
              label="Darendeli (2001), clean sand")
    left.set_ylabel("G / G_max")
    right.plot([r["strain_amplitude"] for r in rows], [r["damping_ratio"] for r in rows], ".",
               color="0.6", label="DEM, every cycle")
    right.plot(amplitudes, damping, "o-", color="C0", label="DEM, first cycle")
    right.plot(strains, [h for _, h in lab], "-", color="C3", label="Darendeli (2001), clean sand")
    right.set_ylabel("damping ratio h")
    for ax in (left, right):
        ax.set_xscale("log")
        ax.set_xlabel("shear strain amplitude γ_a")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{name}: strain-controlled cycles at p'0 = {p0 / 1e3:.0f} kPa; "
                 "Darendeli at the same p', PI 0, 1 Hz, 10 cycles", fontsize=9)
    fig.tight_layout()
    tmp = os.path.join(out, "modulus_curve.tmp.png")
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, os.path.join(out, "modulus_curve.png"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", required=True, help="experiment file (JSON)")
    parser.add_argument("--run", help="the experiment's run folder, with consolidated.h5")
    parser.add_argument("--out", required=True, help="the curve's folder")
    parser.add_argument("--bin", required=True, help="folder of the tool executables")
    args = parser.parse_args()
    try:
        write_summary(args)
    except ModulusError as e:
        sys.exit(f"modulus_curve: error: {e}")


if __name__ == "__main__":
    main()
