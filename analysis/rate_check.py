#!/usr/bin/env python3
"""Rate-convergence check of the cyclic stage (issue 7): the same cyclic shear from the same
consolidated state at a rate and at half of it, compared on the clock of cycles.

Inputs are dem-series CSVs of the two cyclic checkpoints (`dem-series X.h5 --csv OUT`). Printed
and written as Markdown: per run the rate, the largest inertial number, the cycles to initial
liquefaction (p' < 0.05 p'0, report.py's definition) and the residual strain at the end; then
the change of the effective stress path: the RMS and largest difference of p'(N) and tau(N) over
the cycles both runs cover before the first of them liquefies, normalised by p'0, and the same
over the whole common range.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import report  # noqa: E402
import tables as tb  # noqa: E402


def cyclic_rows(path):
    series = tb.Series(path)
    mask = series.last_segment(name="cyclic")
    if mask is None:
        raise SystemExit(f"rate_check: {path}: no cyclic segment")
    return series.rows(mask)


def describe(rows, p0):
    liq = report.liquefaction(rows, p0)
    clock = liq["clock"]
    initial = liq["initial"]
    rate = np.abs(rows["shear_rate"]) if "shear_rate" in rows else None
    return {
        "clock": clock,
        "cycles_to_liquefaction": float(clock[initial]) if initial is not None else None,
        "residual_strain": float(rows["strain_zx"][-1]),
        "max_inertial": float(np.nanmax(rows["inertial_number"])),
        "rate": float(np.nanmax(rate)) if rate is not None and rate.size else None,
        "cycles": float(clock[-1]),
    }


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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", required=True, help="series CSV of the cyclic stage at the rate")
    ap.add_argument("--halved", required=True, help="series CSV of the same stage at half the rate")
    ap.add_argument("--p0", type=float, required=True, help="consolidation stress p'0 (Pa)")
    ap.add_argument("--out", required=True, help="Markdown file to write")
    args = ap.parse_args()

    ra, rb = cyclic_rows(args.reference), cyclic_rows(args.halved)
    a, b = describe(ra, args.p0), describe(rb, args.p0)
    liquefied = [x["cycles_to_liquefaction"] for x in (a, b) if x["cycles_to_liquefaction"]]
    common = min(a["cycles"], b["cycles"])
    before = min(liquefied + [common])
    pre = path_difference(a, ra, b, rb, args.p0, before)
    whole = path_difference(a, ra, b, rb, args.p0, common)

    def fmt(value, spec):
        return "—" if value is None else format(value, spec)

    lines = [
        "| run | shear rate (1/s) | max inertial number | cycles to initial liquefaction | "
        "residual γ at the end (%) |",
        "|---|---|---|---|---|",
    ]
    for name, x in (("reference", a), ("half rate", b)):
        lines.append(
            f"| {name} | {fmt(x['rate'], '.3g')} | {fmt(x['max_inertial'], '.2e')} | "
            f"{fmt(x['cycles_to_liquefaction'], '.2f')} | {100 * x['residual_strain']:+.2f} |"
        )
    lines += [
        "",
        "Change of the effective stress path, |Δ|/p′₀ on the clock of cycles:",
        "",
        "| window | p′ RMS | p′ max | τ RMS | τ max |",
        "|---|---|---|---|---|",
        f"| before the first liquefaction (0–{before:.2f} cycles) | {pre['p'][0]:.3f} | "
        f"{pre['p'][1]:.3f} | {pre['tau'][0]:.3f} | {pre['tau'][1]:.3f} |",
        f"| common range (0–{common:.2f} cycles) | {whole['p'][0]:.3f} | {whole['p'][1]:.3f} | "
        f"{whole['tau'][0]:.3f} | {whole['tau'][1]:.3f} |",
    ]
    text = "\n".join(lines) + "\n"
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, args.out)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
