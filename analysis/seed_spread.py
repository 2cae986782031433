#!/usr/bin/env python3
"""Specimen-to-specimen spread of the study's findings (`make seeds`).

Reads the tables of several runs of one experiment that differ only in the specimen seed
(runs/<exp>-seed<n>/tables, written by `make seeds`) and writes a Markdown file with two tables:

1. **The findings per seed**: the numbers that the findings table of the report scores, row by
   row (specimen, liquefaction and [a], the P_s/P_r and Z of the zero-stress and recovery
   phases, the anisotropy after reconsolidation and its isotropic point, the roses), one column
   per seed, with the range over the seeds.
2. **The monotonic anisotropy** A = (tau+ + tau-)/p'0 (report.py's definition: tau at +2 % of
   positive and -2 % of negative constant-volume shear) after the first consolidation and after
   reconsolidation at each residual state, per seed, with the mean and the standard deviation.
   The noise floor is the RMS over the seeds of A after the first consolidation: an
   isotropically consolidated specimen has no preferred direction, so any A there is chance (a
   finite specimen's fabric). A state's anisotropy is called significant where |mean A| exceeds
   twice the floor.
"""
import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report  # noqa: E402
import tables as tb  # noqa: E402


def median_or_none(values):
    values = np.asarray(values, dtype=float)
    return float(np.median(values)) if values.size else None


def value_at_zero_strain(points):
    """A quantity at 0 % residual strain, linear between the two states that bracket 0 (points:
    [(residual strain, value)]); None where no pair of states brackets 0."""
    points = sorted((s, v) for s, v in points if s is not None and v is not None)
    for (s0, v0), (s1, v1) in zip(points, points[1:]):
        if s0 <= 0.0 <= s1 and s1 > s0:
            return v0 + (v1 - v0) * (0.0 - s0) / (s1 - s0)
    return None


def percent(value):
    return None if value is None else value * 100


def cyclic_phases(tables):
    """The cyclic stage of one run read as the findings read it: its rows, report.liquefaction
    and report.phases (the zero-stress phase emptied where the run never liquefied: the phases
    come after initial liquefaction, and report.phases' fallback on the last two cycles selects
    reversals, not a phase), and the medians the findings score, as fractions: N_L (cycles to
    initial liquefaction), Ps_zero and Pr_zero (zero-stress phase), Ps_recovery, Pr_recovery
    and Z_recovery (where |tau| >= 0.5 tau_amp after the onset). None without a cyclic stage
    of more than two samples or without p'0; a median is None where its phase is empty."""
    p0 = tb.reference_pressure(tables)
    rows = tb.cyclic_rows(tables)
    if rows is None or len(rows["p"]) <= 2 or not p0:
        return None
    amplitude = tb.shear_amplitude(rows) or float("nan")
    liq = report.liquefaction(rows, p0, report.engine_onset_step(tables))
    ph = report.phases(rows, p0, amplitude, liq)
    initial = liq["initial"]
    if initial is None:
        ph = {**ph, "zero": np.zeros_like(ph["zero"]), "entries": [], "exits": []}
    zero, back = ph["zero"], ph["recovered"]
    return {"rows": rows, "p0": p0, "amplitude": amplitude, "liquefaction": liq, "phases": ph,
            "N_L": liq["initial_cycles"],
            "Ps_zero": median_or_none(rows["P_s"][zero]),
            "Pr_zero": median_or_none(rows["P_r"][zero]),
            "Ps_recovery": median_or_none(rows["P_s"][back]),
            "Pr_recovery": median_or_none(rows["P_r"][back]),
            "Z_recovery": median_or_none(rows["coordination"][back])}


def findings_metrics(tables):
    """The report's scored numbers of one run: [(finding row, quantity, value, format)], value
    None where the run lacks what it needs. Formats: a str.format spec, or 'pct' (a strain)."""
    out = []
    add = lambda row, name, value, fmt: out.append((row, name, value, fmt))  # noqa: E731
    specimen = tables.inspect("specimen") or {}
    consolidated = tables.inspect("consolidated") or {}
    add(1, "e₀ before consolidation", specimen.get("void_ratio"), ".4f")
    add(1, "Z = 2C/N after consolidation", consolidated.get("coordination"), ".2f")

    p0 = tb.reference_pressure(tables)
    cyclic = cyclic_phases(tables)
    if cyclic is not None:
        rows, liq, ph = cyclic["rows"], cyclic["liquefaction"], cyclic["phases"]
        initial = liq["initial"]
        add(2, "cycles to initial liquefaction", cyclic["N_L"], ".2f")
        add(2, "residual strain at [a]", tables.residual_strain("a"), "pct")
        summary = report.event_summary(tables, "a", "cyclic") or {}
        # [a] is the cap where the last reversal came from cyclic.max_strain (tau ~ 0 there, so
        # the final unloading ends at once) or the final unloading itself reached it.
        reversals = summary.get("reversals") or []
        at_cap = (summary.get("final_unloading_stopped_at_strain_limit")
                  or (reversals and reversals[-1].get("strain_limited")))
        add(2, "[a] at the strain cap (1) or where τ returned to 0 (0)",
            None if not summary else float(bool(at_cap)), ".0f")
        add(2, "half-cycles ended by the strain cap", summary.get("strain_limited_half_cycles"),
            ".0f")
        after = np.arange(len(rows["tau"])) >= initial if initial is not None else None
        add(2, "largest \\|τ\\| after initial liquefaction (kPa)",
            float(np.max(np.abs(rows["tau"][after]))) * report.KPA if after is not None else None,
            ".1f")
        back = ph["recovered"]
        add(3, "P_s, zero-stress phase, median (%)", percent(cyclic["Ps_zero"]), ".0f")
        add(3, "P_r, zero-stress phase, median (%)", percent(cyclic["Pr_zero"]), ".0f")
        add(3, "samples with \\|τ\\| ≥ 0.5 τ_amp after liquefaction", float(np.count_nonzero(back)),
            ".0f")
        add(3, "P_s there, median (%)", percent(cyclic["Ps_recovery"]), ".0f")
        add(3, "P_r there, median (%)", percent(cyclic["Pr_recovery"]), ".0f")
        Z = rows["coordination"]
        add(4, "Z just before stress loss, median", median_or_none(Z[ph["entries"]]), ".2f")
        add(4, "Z just after stress returns, median", median_or_none(Z[ph["exits"]]), ".2f")
        add(4, "Z where \\|τ\\| ≥ 0.5 τ_amp after liquefaction, median", cyclic["Z_recovery"],
            ".2f")

    states = [s for s in tables.residual_states()]
    points_A = []
    for state in states:
        m = report.monotonic_anisotropy(tables, state, p0)
        points_A.append((tables.residual_strain(state), m["A"]))
        add(5, f"A at [{state}]", m["A"], "+.3f")
    for state in states:
        recon = tables.inspect(f"recon_{state}")
        add(5, f"τ after reconsolidation at [{state}] (kPa)",
            recon["tau"] * report.KPA if recon and "tau" in recon else None, "+.2f")
    crossings = report.sign_changes(points_A)
    add(6, "residual strain where A changes sign", crossings[0] if crossings else None, "pct")
    add(7, "A at 0 % residual strain (linear between neighbours)",
        value_at_zero_strain(points_A), "+.3f")
    add(7, "A after the first consolidation", report.monotonic_anisotropy(tables, "cons", p0)["A"],
        "+.3f")
    for state in ("a", "c", "e"):
        fabric = tables.fabric(f"recon_{state}")
        add(8, f"fabric anisotropy a at [{state}]", fabric.get("a") if fabric else None, ".2f")
        add(8, f"Fourier axis θ_a at [{state}] (paper angle, °)",
            fabric["fourier"].get("theta_a_paper_deg") if fabric else None, ".0f")
    return out


def formatted(value, fmt):
    if value is None:
        return "–"
    return report.pct(value) if fmt == "pct" else format(value, fmt)


def findings_table(columns):
    """Markdown lines of table 1. columns: [(run name, findings_metrics(...))], in the same
    order of quantities for every run (the order of the first run's quantities is kept)."""
    names = [name for name, _ in columns]
    lines = ["| row | quantity | " + " | ".join(names) + " | range over the seeds |",
             "|---|---|" + "---|" * (len(names) + 1)]
    order = []
    for _, metrics in columns:
        for row, quantity, _, fmt in metrics:
            if (row, quantity) not in [(r, q) for r, q, _ in order]:
                order.append((row, quantity, fmt))
    for row, quantity, fmt in order:
        values = []
        for _, metrics in columns:
            found = [v for r, q, v, _ in metrics if (r, q) == (row, quantity)]
            values.append(found[0] if found else None)
        present = [v for v in values if v is not None and not math.isnan(v)]
        spread = (f"{formatted(min(present), fmt)} … {formatted(max(present), fmt)}"
                  if len(present) > 1 else "–")
        lines.append(f"| {row} | {quantity} | " + " | ".join(formatted(v, fmt) for v in values) +
                     f" | {spread} |")
    return lines


def anisotropy_table(tables_by_run):
    """Markdown lines of table 2 from [(run name, Tables)]."""
    columns = []  # (run name, {state: (A, residual strain)})
    states = ["cons"]
    for name, t in tables_by_run:
        p0 = tb.reference_pressure(t)
        values = {"cons": (report.monotonic_anisotropy(t, "cons", p0)["A"], None)}
        for state in t.residual_states():
            if state not in states:
                states.append(state)
            values[state] = (report.monotonic_anisotropy(t, state, p0)["A"],
                             t.residual_strain(state))
        columns.append((name, values))

    def stats(xs):
        xs = [x for x in xs if x is not None]
        if not xs:
            return None, None
        mean = sum(xs) / len(xs)
        sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else None
        return mean, sd

    cons = [v["cons"][0] for _, v in columns if v["cons"][0] is not None]
    floor = math.sqrt(sum(a * a for a in cons) / len(cons)) if cons else None
    lines = ["A = (τ₊ + τ₋)/p′₀ at ±2 % of constant-volume monotonic shear (analysis/report.py); "
             "`cons` is after the first consolidation, the others after reconsolidation at that "
             "residual state. Noise floor = RMS of A(cons) over the seeds"
             + (f" = {floor:.4f}" if floor is not None else " (no data)") +
             "; a state's anisotropy is significant where |mean A| > 2 × floor.", "",
             "| state | " + " | ".join(name for name, _ in columns) +
             " | mean | sd | significant |",
             "|---|" + "---|" * (len(columns) + 3)]
    for state in states:
        cells, values = [], []
        for _, v in columns:
            a, strain = v.get(state, (None, None))
            values.append(a)
            text = report.num(a, "+.4f")
            if strain is not None:
                text += f" ({report.pct(strain)})"
            cells.append(text)
        mean, sd = stats(values)
        significant = "–"
        if state != "cons" and mean is not None and floor:
            significant = "yes" if abs(mean) > 2 * floor else "no"
        lines.append(f"| {state} | " + " | ".join(cells) +
                     f" | {report.num(mean, '+.4f')} | {report.num(sd, '.4f')} | {significant} |")
    return lines, floor


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", nargs="+", required=True, help="run folders, one per seed")
    ap.add_argument("--out", required=True, help="Markdown file to write")
    args = ap.parse_args()

    tables_by_run = []
    for run in args.runs:
        folder = os.path.join(run, "tables")
        if not os.path.isdir(folder):
            print(f"seed_spread.py: error: {folder} is missing (run `make figures` there)",
                  file=sys.stderr)
            return 1
        tables_by_run.append((os.path.basename(run.rstrip("/")), tb.Tables(folder)))

    anisotropy, floor = anisotropy_table(tables_by_run)
    lines = ["# Specimen-to-specimen spread", "",
             "## The findings per seed", "",
             "The numbers that the report's findings table scores (its row numbers), from each "
             "seed's own tables; P_s, P_r and Z are over the samples of the cyclic series that "
             "the report's phase definitions select. A column is a run folder: "
             "`<exp>-seed<n>` ran with numerics.seed = n, `<exp>` with its experiment file's "
             "seed.", ""]
    lines += findings_table([(name, findings_metrics(t)) for name, t in tables_by_run])
    lines += ["", "## The monotonic anisotropy A", ""] + anisotropy + [""]
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, args.out)
    print(f"seed_spread.py: wrote {args.out} ({len(tables_by_run)} seeds, floor "
          f"{report.num(floor, '.4f')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
