#!/usr/bin/env python3
"""Rate-convergence check of the cyclic and the monotonic stage: the same shear from the same
consolidated state at a rate, at half of it and (the cyclic stage) at a quarter of it; for the
monotonic shear also against the chaos floor, the same shear with a 5 % longer time step.

`make rate-check EXP=<name>` runs the study experiments/studies/rate-check.json on runs/<name>/
(dem-cyclic again from consolidated.h5 with cyclic.strain_rate halved and quartered, into
rate-check/a_half_rate.h5 and a_quarter_rate.h5, and at its own rate with a 5 % longer time
step, a_replica.h5, its chaos floor; and the two monotonic runs below), then this
script, which only reads: dem-series of the checkpoints, then the comparison, written as
Markdown to rate-check/rate_check.md (which the report includes). Printed and written: per run
the rate, the largest inertial number, the cycles to initial liquefaction (p' < 0.05 p'0,
report.py's definition) and the residual strain at the end; per cyclic run what the fidelity
criteria read after the onset (the reversal strains at which tau regained tau_amp, [a], the
medians of Z, P_s and P_r where |tau| >= 0.5 tau_amp), and the half-rate run's verdict on each
cyclic line (onset within one cycle, first two reversals within 2 points, medians within 0.3,
10 and 10 points); then the change of the effective stress path: the RMS and largest
difference of p'(N) and tau(N) over the cycles both runs cover before the first of them
liquefies, normalised by p'0, and the same over the whole common range. The quarter-rate row
is left out where its checkpoint is missing.

The monotonic part: dem-shear --monotonic + again from consolidated.h5 at half of
monotonic.strain_rate (rate-check/mono_half_rate.h5) and at the rate itself with
numerics.dt_factor 5 % larger (rate-check/mono_replica.h5, a change that should not matter).
Each is compared with mono_cons_pos.h5 on a
strain grid over the range both cover: RMS of tau and of p' differences divided by the
experiment-rate run's peak |tau| (bench/bench_accuracy.py's measure), the larger of the two
being the error. The half-rate error within the replica's (the floor) means the monotonic rate
is converged as far as this specimen can tell.
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "pipeline",
                                "make"))
import report  # noqa: E402
from study import SweepError, resolve_experiment  # noqa: E402
import tables as tb  # noqa: E402


def segment_rows(path, kind):
    """The rows of the last segment of a series CSV whose name starts with `kind` ("cyclic",
    "monotonic")."""
    series = tb.Series(path)
    mask = series.last_segment(prefix=kind)
    if mask is None:
        raise SystemExit(f"rate_check: {path}: no {kind} segment")
    return series.rows(mask)


def describe(rows, p0):
    liq = report.liquefaction(rows, p0)
    clock = liq["clock"]
    initial = liq["initial"]
    rate = np.abs(rows["shear_rate"]) if "shear_rate" in rows else None
    return {
        "clock": clock,
        "cycles_to_liquefaction": liq["initial_cycles"],
        "residual_strain": float(rows["strain_zx"][-1]),
        "max_inertial": float(np.nanmax(rows["inertial_number"])),
        "rate": float(np.nanmax(rate)) if rate is not None and rate.size else None,
        "cycles": float(clock[-1]),
    }


# The cyclic lines of the fidelity criteria for the half-rate run (the run at half the rate
# against the experiment's): the onset within one cycle, the first two reversal strains after it
# within 2 points of strain, and the recovery medians within 0.3 in Z and 10 points in P_s, P_r.
ONSET_TOLERANCE_CYCLES = 1.0
REVERSAL_TOLERANCE = 0.02
MEDIAN_TOLERANCES = {"Z": 0.3, "P_s": 0.10, "P_r": 0.10}
# The monotonic line: a rate has converged when its step to the next slower rate changes the
# curve by at most 3 % of the peak |tau|, or by at most twice the chaos floor.
MONOTONIC_STEP_TOLERANCE = 0.03
MONOTONIC_FLOOR_FACTOR = 2.0


def monotonic_converged(error, floor):
    """The monotonic line of the fidelity criteria for one step down the rates."""
    return error <= max(MONOTONIC_STEP_TOLERANCE, MONOTONIC_FLOOR_FACTOR * floor)


# A reversal regained the amplitude when |tau| there is at least this share of tau_amp; a
# reversal the strain cap triggered carries less (tables.shear_amplitude's threshold).
REGAINED_SHARE = 0.9


def cyclic_outcome(rows, p0):
    """What the fidelity criteria read from one cyclic stage: the cycles to initial liquefaction,
    the strains (fractions) of the reversals from that half-cycle on at which tau regained the
    amplitude, up to the first the strain cap triggered, the residual strain and tau at the end,
    and the medians of Z = 2C/N, P_s and P_r over the samples after initial liquefaction with
    |tau| >= 0.5 tau_amp (None where no sample is)."""
    amplitude = tb.shear_amplitude(rows) or float("nan")
    liq = report.liquefaction(rows, p0)
    initial = liq["initial"]
    out = {"amplitude": amplitude, "cycles_to_liquefaction": None, "reversals": [],
           "residual_strain": float(rows["strain_zx"][-1]), "final_tau": float(rows["tau"][-1]),
           "medians": {"Z": None, "P_s": None, "P_r": None}, "recovered_samples": 0}
    if initial is None:
        return out
    out["cycles_to_liquefaction"] = float(liq["clock"][initial])
    # The reversal that ends the half-cycle of the onset is the first one after its sample.
    for k in liq["reversals"]:
        if k < initial:
            continue
        if abs(rows["tau"][k]) < REGAINED_SHARE * amplitude:
            break
        out["reversals"].append(float(rows["strain_zx"][k]))
    recovered = report.phases(rows, p0, amplitude, liq)["recovered"]
    out["recovered_samples"] = int(np.count_nonzero(recovered))
    if out["recovered_samples"]:
        for name, column in (("Z", "coordination"), ("P_s", "P_s"), ("P_r", "P_r")):
            out["medians"][name] = float(np.median(rows[column][recovered]))
    return out


def half_rate_verdicts(reference, halved):
    """(criterion, holds, text) for each cyclic line of the half-rate check; holds is None where
    a run lacks what the criterion compares."""
    verdicts = []
    na, nb = reference["cycles_to_liquefaction"], halved["cycles_to_liquefaction"]
    if na is None or nb is None:
        verdicts.append(("onset within one cycle", None, "a run does not liquefy"))
    else:
        verdicts.append(("onset within one cycle", abs(nb - na) <= ONSET_TOLERANCE_CYCLES,
                         f"{nb:.2f} against {na:.2f} cycles"))
    ra, rb = reference["reversals"], halved["reversals"]
    for i, label in ((0, "first"), (1, "second")):
        name = f"{label} reversal after the onset within 2 points"
        if len(ra) <= i or len(rb) <= i:
            verdicts.append((name, None, "a run has no such reversal that regained τ_amp"))
        else:
            verdicts.append((name, abs(rb[i] - ra[i]) <= REVERSAL_TOLERANCE,
                             f"{100 * rb[i]:+.1f} against {100 * ra[i]:+.1f} %"))
    for key, tolerance in MEDIAN_TOLERANCES.items():
        unit = "" if key == "Z" else " points"
        scale = 1.0 if key == "Z" else 100.0
        name = f"recovery median of {key} within {scale * tolerance:g}{unit}"
        ma, mb = reference["medians"][key], halved["medians"][key]
        if ma is None or mb is None:
            verdicts.append((name, None, "a run has no sample with \\|τ\\| ≥ 0.5 τ_amp after the onset"))
        else:
            verdicts.append((name, abs(mb - ma) <= tolerance,
                             f"{scale * mb:.2f} against {scale * ma:.2f}"))
    return verdicts


def outcome_cells(x):
    """The Markdown cells of one cyclic outcome: N_L, the reversal strains after the onset,
    [a] with tau there, and the recovery medians with their number of samples."""
    def median(key, scale, fmt):
        value = x["medians"][key]
        return "–" if value is None else format(scale * value, fmt)
    reversals = " ".join(f"{100 * g:+.1f}" for g in x["reversals"]) or "none"
    medians = (f"{median('Z', 1, '.2f')} / {median('P_s', 100, '.0f')} % / "
               f"{median('P_r', 100, '.0f')} % ({x['recovered_samples']})"
               if x["recovered_samples"] else "– (no sample)")
    return [report.num(x["cycles_to_liquefaction"], ".2f"), reversals,
            f"{100 * x['residual_strain']:+.2f} % (τ {x['final_tau'] / 1e3:+.2f} kPa)", medians]


def outcome_row(name, rate, x):
    """One Markdown row of the three-rate table."""
    return "| " + " | ".join([name, f"{rate:g}"] + outcome_cells(x)) + " |"


def path_difference(a, ra, b, rb, p0, until):
    """RMS and max of |p'_a - p'_b| and |tau_a - tau_b| on a common cycle grid up to `until`."""
    grid = np.linspace(0.0, until, 2000)
    out = {}
    for column in ("p", "tau"):
        fa = np.interp(grid, a["clock"], ra[column])
        fb = np.interp(grid, b["clock"], rb[column])
        d = np.abs(fa - fb) / p0
        out[column] = (float(np.sqrt(np.mean(d * d))), float(d.max()))
    return out


def export_series(command):
    """Runs a reading tool (dem-series) and fails with its status."""
    print("rate_check: " + " ".join(command), file=sys.stderr, flush=True)
    subprocess.run(command, check=True)


def require(path):
    if not os.path.exists(path):
        raise SystemExit(f"rate_check: {path} is missing: run make rate-check, which runs the "
                         "study experiments/studies/rate-check.json first")
    return path


def curve_error(reference, other, points=500):
    """RMS of tau and p' differences on a common strain grid (from the start to the smaller of
    the two final |gamma|), each over the reference's peak |tau|: {"tau", "p", "error"}."""
    g_ref = np.abs(reference["strain_zx"] - reference["strain_zx"][0])
    g_other = np.abs(other["strain_zx"] - other["strain_zx"][0])
    grid = np.linspace(0.0, min(g_ref[-1], g_other[-1]), points)
    scale = float(np.max(np.abs(reference["tau"])))
    out = {}
    for column in ("tau", "p"):
        d = np.interp(grid, g_ref, reference[column]) - np.interp(grid, g_other, other[column])
        out[column] = float(np.sqrt(np.mean(d * d))) / scale
    out["error"] = max(out["tau"], out["p"])
    out["strain"] = float(grid[-1])
    return out


def resolve(args):
    """The experiment with every default filled in (dem-config --resolve)."""
    try:
        return resolve_experiment(args.config, args.bin)
    except SweepError as e:
        raise SystemExit(f"rate_check: {e}")


def monotonic_check(args, out_dir):
    """Markdown lines of the monotonic rate check (runs what is missing)."""
    resolved = resolve(args)
    rate = float(resolved["monotonic"]["strain_rate"])
    dt_factor = float(resolved["numerics"]["dt_factor"])
    reference = os.path.join(args.run, "mono_cons_pos.h5")
    if not os.path.exists(reference):
        return [f"No monotonic check: {reference} is missing."]
    runs = {"half rate": require(os.path.join(out_dir, "mono_half_rate.h5")),
            "replica": require(os.path.join(out_dir, "mono_replica.h5"))}
    rows = {}
    for name, checkpoint in (("experiment rate", reference),) + tuple(runs.items()):
        csv = os.path.join(out_dir, os.path.basename(checkpoint).replace(".h5", ".series.csv"))
        export_series([os.path.join(args.bin, "dem-series"), checkpoint, "--csv", csv])
        rows[name] = segment_rows(csv, "monotonic")
    half = curve_error(rows["experiment rate"], rows["half rate"])
    floor = curve_error(rows["experiment rate"], rows["replica"])
    verdict = "within" if half["error"] <= floor["error"] else "outside"
    converged = monotonic_converged(half["error"], floor["error"])
    return [
        "",
        f"The monotonic shear after consolidation (`mono_cons_pos.h5`, monotonic.strain_rate = "
        f"{rate:g} 1/s) against the same shear at {rate / 2:g} 1/s (`rate-check/mono_half_rate.h5`) "
        f"and against a replica at {rate:g} 1/s with numerics.dt_factor {dt_factor:g} × 1.05 "
        "(`rate-check/mono_replica.h5`), whose difference is the chaos floor. RMS differences "
        "on a strain grid over the range both cover, divided by the experiment-rate run's peak "
        f"|τ| ({np.max(np.abs(rows['experiment rate']['tau'])) * report.KPA:.1f} kPa):",
        "",
        "| compared with | up to γ | τ RMS | p′ RMS | error (the larger) |",
        "|---|---|---|---|---|",
        f"| half rate | {100 * half['strain']:.1f} % | {half['tau']:.3f} | {half['p']:.3f} | "
        f"{half['error']:.3f} |",
        f"| replica (chaos floor) | {100 * floor['strain']:.1f} % | {floor['tau']:.3f} | "
        f"{floor['p']:.3f} | {floor['error']:.3f} |",
        "",
        f"The monotonic rate's error is {verdict} its floor "
        f"({half['error']:.3f} against {floor['error']:.3f}); by the fidelity criteria (at most "
        f"{MONOTONIC_STEP_TOLERANCE:g} or {MONOTONIC_FLOOR_FACTOR:g} times the floor) the rate "
        f"has {'' if converged else 'not '}converged.",
    ]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True, help="run folder (runs/<exp>) with a.h5, consolidated.h5")
    ap.add_argument("--config", required=True, help="the experiment's JSON file")
    ap.add_argument("--bin", required=True, help="folder of the tool executables")
    args = ap.parse_args()

    rate = float(resolve(args)["cyclic"]["strain_rate"])
    out_dir = os.path.join(args.run, "rate-check")
    runs = [("experiment rate", rate, require(os.path.join(args.run, "a.h5")), "reference"),
            ("half rate", rate / 2, require(os.path.join(out_dir, "a_half_rate.h5")), "halved")]
    quarter = os.path.join(out_dir, "a_quarter_rate.h5")
    if os.path.exists(quarter):
        runs.append(("quarter rate", rate / 4, quarter, "quartered"))
    replica = os.path.join(out_dir, "a_replica.h5")
    if os.path.exists(replica):
        runs.append(("replica, dt × 1.05 (chaos floor)", rate, replica, "replica"))
    csv = {}
    for _, _, checkpoint, name in runs:
        csv[name] = os.path.join(out_dir, f"{name}.series.csv")
        export_series([os.path.join(args.bin, "dem-series"), checkpoint, "--csv", csv[name],
             "--json", os.path.join(out_dir, f"{name}.lineage.json")])
    with open(os.path.join(out_dir, "reference.lineage.json")) as f:
        p0 = float(json.load(f)["controller"]["p0"])

    rows = {name: segment_rows(csv[name], "cyclic") for _, _, _, name in runs}
    ra, rb = rows["reference"], rows["halved"]
    a, b = describe(ra, p0), describe(rb, p0)
    # The change of the stress path against the experiment's run, for the half-rate run and
    # for the replica (its chaos floor): (label, window end before liquefaction, common end,
    # before, whole).
    path_rows = []
    for label, name in (("half rate", "halved"), ("replica (chaos floor)", "replica")):
        if name not in rows:
            continue
        x = describe(rows[name], p0)
        liquefied = [y["cycles_to_liquefaction"] for y in (a, x) if y["cycles_to_liquefaction"]]
        common = min(a["cycles"], x["cycles"])
        before = min(liquefied + [common])
        path_rows.append((label, before, common,
                          path_difference(a, ra, x, rows[name], p0, before),
                          path_difference(a, ra, x, rows[name], p0, common)))

    lines = [
        f"The cyclic stage run again from `consolidated.h5`: at the experiment's "
        f"cyclic.strain_rate = {rate:g} 1/s (`a.h5`), at {rate / 2:g} 1/s "
        "(`rate-check/a_half_rate.h5`) and, where it was run, at "
        f"{rate / 4:g} 1/s (`rate-check/a_quarter_rate.h5`), and once more at {rate:g} 1/s with "
        "numerics.dt_factor 5 % larger (`rate-check/a_replica.h5`), a change that should not "
        "matter: its differences are the chaos floor (`make rate-check`).",
        "",
        "| run | shear rate (1/s) | max inertial number | cycles to initial liquefaction | "
        "residual γ at the end (%) |",
        "|---|---|---|---|---|",
    ]
    for name, x in (("experiment rate", a), ("half rate", b)):
        lines.append(
            f"| {name} | {report.num(x['rate'], '.3g')} | {report.num(x['max_inertial'], '.2e')} | "
            f"{report.num(x['cycles_to_liquefaction'], '.2f')} | {100 * x['residual_strain']:+.2f} |"
        )
    outcomes = {name: cyclic_outcome(rows[name], p0) for _, _, _, name in runs}
    lines += [
        "",
        "After initial liquefaction (p′ < 0.05 p′₀): the strains of the reversals at which τ "
        "regained τ_amp, from the half-cycle of the onset on up to the first the strain cap "
        "ended; [a], the residual strain at the end, with τ there; and the medians of Z = 2C/N, "
        "P_s and P_r over the samples after the onset with |τ| ≥ 0.5 τ_amp (their number in "
        "brackets):",
        "",
        "| run | rate (1/s) | N_L (cycles) | reversal strains after the onset (%) | [a] | "
        "medians Z / P_s / P_r (samples) |",
        "|---|---|---|---|---|---|",
    ]
    for label, run_rate, _, name in runs:
        lines.append(outcome_row(label, run_rate, outcomes[name]))
    verdicts = half_rate_verdicts(outcomes["reference"], outcomes["halved"])
    floor = (half_rate_verdicts(outcomes["reference"], outcomes["replica"])
             if "replica" in outcomes else None)
    lines += [
        "",
        "The half-rate run against the experiment's, line by line (the fidelity criteria; [a] "
        "depends on how many half-cycles follow the onset and is not held to the experiment's), "
        "beside the replica's differences where it was run:",
        "",
        "| criterion | half rate against experiment rate | holds | replica against experiment "
        "rate |",
        "|---|---|---|---|",
    ]
    for i, (criterion, holds, text) in enumerate(verdicts):
        mark = "–" if holds is None else ("yes" if holds else "**no**")
        lines.append(f"| {criterion} | {text} | {mark} | {floor[i][2] if floor else '–'} |")
    lines += [
        "",
        "Change of the effective stress path against the experiment's run, |Δ|/p′₀ on the "
        "clock of cycles:",
        "",
        "| run | window | p′ RMS | p′ max | τ RMS | τ max |",
        "|---|---|---|---|---|---|",
    ]
    for label, before, common, pre, whole in path_rows:
        lines += [
            f"| {label} | before the first liquefaction (0–{before:.2f} cycles) | "
            f"{pre['p'][0]:.3f} | {pre['p'][1]:.3f} | {pre['tau'][0]:.3f} | {pre['tau'][1]:.3f} |",
            f"| {label} | common range (0–{common:.2f} cycles) | {whole['p'][0]:.3f} | "
            f"{whole['p'][1]:.3f} | {whole['tau'][0]:.3f} | {whole['tau'][1]:.3f} |",
        ]
    lines += monotonic_check(args, out_dir)
    text = "\n".join(lines) + "\n"
    out = os.path.join(out_dir, "rate_check.md")
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, out)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
