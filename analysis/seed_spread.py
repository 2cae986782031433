#!/usr/bin/env python3
"""Specimen-to-specimen spread of the induced anisotropy (`make seeds`, issue 7).

Reads the tables of several runs of one experiment that differ only in the specimen seed
(runs/<exp>-seed<n>/tables, written by `make seeds`) and writes a Markdown table of the
monotonic anisotropy A = (tau+ + tau-)/p'0 (report.py's definition: tau at +2 % of positive
and -2 % of negative constant-volume shear) after the first consolidation and after
reconsolidation at each residual state, per seed, with the mean and the standard deviation.

The noise floor is the RMS over the seeds of A after the first consolidation: an isotropically
consolidated specimen has no preferred direction, so any A there is chance (a finite specimen's
fabric). A state's anisotropy is called significant where |mean A| exceeds twice the floor.
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report  # noqa: E402
import tables as tb  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", nargs="+", required=True, help="run folders, one per seed")
    ap.add_argument("--out", required=True, help="Markdown file to write")
    args = ap.parse_args()

    columns = []  # (run name, {state: (A, residual strain)})
    states = ["cons"]
    for run in args.runs:
        folder = os.path.join(run, "tables")
        if not os.path.isdir(folder):
            print(f"seed_spread.py: error: {folder} is missing (run `make figures` there)",
                  file=sys.stderr)
            return 1
        t = tb.Tables(folder)
        p0 = tb.reference_pressure(t)
        values = {"cons": (report.monotonic_anisotropy(t, "cons", p0)["A"], None)}
        for state in t.residual_states():
            if state not in states:
                states.append(state)
            values[state] = (report.monotonic_anisotropy(t, state, p0)["A"],
                             t.residual_strain(state))
        columns.append((os.path.basename(run.rstrip("/")), values))

    def stats(xs):
        xs = [x for x in xs if x is not None]
        if not xs:
            return None, None
        mean = sum(xs) / len(xs)
        sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else None
        return mean, sd

    cons = [v["cons"][0] for _, v in columns if v["cons"][0] is not None]
    floor = math.sqrt(sum(a * a for a in cons) / len(cons)) if cons else None
    lines = ["# Specimen-to-specimen spread of the anisotropy A", "",
             "A = (τ₊ + τ₋)/p′₀ at ±2 % of constant-volume monotonic shear (analysis/report.py); "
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
    lines.append("")
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, args.out)
    print(f"seed_spread.py: wrote {args.out} ({len(columns)} seeds, floor "
          f"{report.num(floor, '.4f')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
