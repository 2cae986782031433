#!/usr/bin/env python3
"""The liquefaction resistance curve of a sweep over cyclic.csr (and seeds): CSR against the
number of cycles to initial liquefaction N_L, beside laboratory data.

    liquefaction_curve.py SWEEP_FOLDER [--reference CSV] [--max-cycles N]

reads SWEEP_FOLDER/summary.csv (pipeline/make/study.py summary: one row per point with the columns
`csr`, optionally `seed`, and `N_L_cycles`, empty when the point did not liquefy) and writes
SWEEP_FOLDER/liquefaction_curve.md and liquefaction_curve.png. A point that did not liquefy
within its cycles is a run-out, drawn at N = --max-cycles with an arrow.

The reference CSV (experiments/reference/toyoura_liquefaction.csv) holds laboratory points:
source_key, csr, csr_definition, n_cycles, failure_criterion, relative_density_percent,
void_ratio, confining_kPa, test_type, citation. The DEM's CSR is tau_amp / p'0 after isotropic
consolidation, which equals tau / sigma'_v0 of an isotropically consolidated torsional test;
triaxial points (sigma_d / 2 sigma'_0) are drawn with their own marker, as they are.
Standard library, and Matplotlib for the figure.
"""
import argparse
import csv
import math
import os
import statistics
import sys


def load_points(summary_csv):
    with open(summary_csv, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows or "csr" not in rows[0] or "N_L_cycles" not in rows[0]:
        raise ValueError(f"{summary_csv}: needs the columns csr and N_L_cycles "
                         "(a sweep over cyclic.csr with the cyclic stage)")
    points = []
    for row in rows:
        if row.get("a_done") == "no":
            continue
        n = row.get("N_L_cycles", "")
        points.append({"csr": float(row["csr"]), "seed": row.get("seed", ""),
                       "n_l": float(n) if n not in ("", None) else None})
    return points


def load_reference(path):
    if not path or not os.path.exists(path):
        return []
    with open(path, encoding="utf-8") as f:
        return [r for r in csv.DictReader(f) if r.get("csr") and r.get("n_cycles")]


def by_csr(points):
    groups = {}
    for p in points:
        groups.setdefault(p["csr"], []).append(p)
    return dict(sorted(groups.items()))


def write_report(folder, points, reference, max_cycles):
    groups = by_csr(points)
    seeds = sorted({p["seed"] for p in points})
    lines = ["# Liquefaction resistance curve", "",
             "Cycles to initial liquefaction (p' < 0.05 p'0) at each CSR = τ_amp/p'0, one "
             f"column per seed; '> {max_cycles}' is a specimen that did not liquefy within "
             f"{max_cycles} cycles.", "",
             "| CSR | " + " | ".join(f"seed {s}" if s else "N_L" for s in seeds)
             + " | median N_L | spread (max/min) |",
             "|---|" + "---|" * (len(seeds) + 2)]
    for csr, members in groups.items():
        cells = []
        values = []
        for seed in seeds:
            found = [p for p in members if p["seed"] == seed]
            n = found[0]["n_l"] if found else None
            cells.append(f"{n:g}" if n is not None else (f"> {max_cycles}" if found else ""))
            values.append(n if n is not None else math.inf)
        finite = [v for v in values if math.isfinite(v)]
        median = statistics.median(values) if values else math.inf
        spread = (max(finite) / min(finite)) if len(finite) > 1 and min(finite) > 0 else None
        lines.append(f"| {csr:g} | " + " | ".join(cells) + " | "
                     + (f"{median:g}" if math.isfinite(median) else f"> {max_cycles}") + " | "
                     + (f"{spread:.2f}" if spread else "") + " |")
    if reference:
        lines += ["", "Laboratory points beside it:", "",
                  "| source | CSR | definition | N | criterion | D_r (%) | e | σ' (kPa) | test |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in reference:
            lines.append("| " + " | ".join(r.get(k, "") for k in (
                "source_key", "csr", "csr_definition", "n_cycles", "failure_criterion",
                "relative_density_percent", "void_ratio", "confining_kPa", "test_type")) + " |")
        citations = sorted({(r["source_key"], r.get("citation", "")) for r in reference})
        lines += ["", "Sources: " + "; ".join(f"{k}: {c}" for k, c in citations) + "."]
    else:
        lines += ["", "No laboratory reference points were given (--reference)."]
    tmp = os.path.join(folder, "liquefaction_curve.md.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, os.path.join(folder, "liquefaction_curve.md"))


def plot(folder, points, reference, max_cycles):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("liquefaction_curve: Matplotlib missing, no figure", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(6, 4.2))
    seeds = sorted({p["seed"] for p in points})
    drew_runout = False
    for k, seed in enumerate(seeds):
        mine = [p for p in points if p["seed"] == seed]
        liquefied = [p for p in mine if p["n_l"] is not None]
        runouts = [p for p in mine if p["n_l"] is None]
        color = f"C{k}"
        ax.plot([p["n_l"] for p in liquefied], [p["csr"] for p in liquefied], "o", color=color,
                label=f"DEM, seed {seed}" if seed else "DEM")
        for p in runouts:
            ax.annotate("", xy=(max_cycles * 1.6, p["csr"]), xytext=(max_cycles, p["csr"]),
                        arrowprops={"arrowstyle": "->", "color": color})
            ax.plot(max_cycles, p["csr"], ">", color=color,
                    label=None if drew_runout else f"no liquefaction in {max_cycles} cycles")
            drew_runout = True
    medians = []
    for csr, members in by_csr(points).items():
        values = [p["n_l"] if p["n_l"] is not None else math.inf for p in members]
        median = statistics.median(values)
        if math.isfinite(median):
            medians.append((median, csr))
    if medians:
        ax.plot([m for m, _ in medians], [c for _, c in medians], "-", color="0.3",
                label="DEM, median over seeds")
    sources = sorted({r["source_key"] for r in reference})
    for k, source in enumerate(sources):
        mine = [r for r in reference if r["source_key"] == source]
        triaxial = "triax" in (mine[0].get("test_type", "").lower())
        first = mine[0]
        density = f", D_r {first['relative_density_percent']} %" if first.get(
            "relative_density_percent") else ""
        ax.plot([float(r["n_cycles"]) for r in mine], [float(r["csr"]) for r in mine],
                "^" if triaxial else "s", markerfacecolor="none", color=f"C{k + len(seeds)}",
                label=f"{source}{density}")
    ax.set_xscale("log")
    ax.set_xlabel("cycles to liquefaction N_L (DEM: p' < 0.05 p'0)")
    ax.set_ylabel("CSR = τ_amp / p'0")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    tmp = os.path.join(folder, "liquefaction_curve.tmp.png")
    fig.savefig(tmp, dpi=130)
    plt.close(fig)
    os.replace(tmp, os.path.join(folder, "liquefaction_curve.png"))


def write_curve(folder, reference_csv=None, max_cycles=30):
    points = load_points(os.path.join(folder, "summary.csv"))
    reference = load_reference(reference_csv)
    write_report(folder, points, reference, max_cycles)
    plot(folder, points, reference, max_cycles)
    return points


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", help="the sweep's folder, with summary.csv")
    parser.add_argument("--reference", help="laboratory points (CSV)")
    parser.add_argument("--max-cycles", type=int, default=30)
    args = parser.parse_args()
    try:
        write_curve(args.folder, args.reference, args.max_cycles)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"liquefaction_curve: error: {e}")


if __name__ == "__main__":
    main()
