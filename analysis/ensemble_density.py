#!/usr/bin/python3
"""Cycles to liquefaction against relative density over ensembles (`make ensemble-density`).

    ensemble_density.py ENSEMBLE_FOLDER ... --out FOLDER

Each ENSEMBLE_FOLDER is the output of `make ensemble` (its seeds.csv, one row per seed). Each
is one point of N(D_r): its seeds' D_r in this law's terms, N_L (cycles to initial
liquefaction, p' < 0.05 p'0) and cycles to [a] (the cyclic stage's cycles where it ended on
the residual strain). Writes into FOLDER:

  density_points.csv  one row per ensemble and metric (N_L, cycles_to_a): the seeds, their
                      D_r and e0 medians, how many of them reached the event (a seed that
                      never liquefied, or whose stage ended at cyclic.max_cycles, has no value:
                      its count is censored, not small), the median over those that did, its
                      bootstrap 95 % CI (ensemble.py's), min and max
  density_seeds.csv   every seed of every ensemble: D_r, e0, the cyclic stage's end, N_L,
                      cycles_to_a
  n_dr.md             both tables and what they mean
  n_dr.png            N_L and cycles to [a] against D_r: every seed, the median and its CI,
                      the paper's [a] after 10 cycles

Units: D_r and e0 as fractions in the CSV files (D_r in % in the figure), cycles in cycles.
Every file is written to a temporary and renamed. Reads only: it starts no stage.
"""
import argparse
import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "pipeline", "make"))
import ensemble  # noqa: E402
from experiment_stamps import write_if_changed  # noqa: E402

METRICS = {"N_L": "cycles to initial liquefaction (p′ < 0.05 p′₀)",
           "cycles_to_a": "cycles to [a] (the residual-strain end)"}
# The paper's specimen reached [a] after its 10 cycles of CSR 0.25 (paper §3).
PAPER_CYCLES_TO_A = 10
POINT_COLUMNS = ["ensemble", "metric", "n_seeds", "n_reached", "D_r_median", "D_r_min",
                 "D_r_max", "e0_median", "median", "ci_low", "ci_high", "min", "max", "engines"]
SEED_COLUMNS = ["ensemble", "seed", "engine", "D_r", "e0", "cyclic_end", "N_L", "cycles_to_a"]


class DensityError(Exception):
    pass


def number(text):
    """A seeds.csv cell as a float, None where it is empty."""
    if text is None or text.strip() == "":
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def read_ensemble(folder):
    """(name, seed rows) of an ensemble folder's seeds.csv; each row's numbers as floats."""
    path = os.path.join(folder, "seeds.csv")
    try:
        with open(path, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise DensityError(f"{path}: {e.strerror} (make ensemble writes it)")
    if not rows:
        raise DensityError(f"{path}: no seeds")
    missing = [c for c in ("seed", "D_r", "e0", "N_L", "cycles_to_a") if c not in rows[0]]
    if missing:
        raise DensityError(f"{path}: no column {', '.join(missing)}")
    seeds = []
    for row in rows:
        try:
            seeds.append({"seed": row["seed"], "engine": row.get("engine", ""),
                          "D_r": number(row["D_r"]), "e0": number(row["e0"]),
                          "cyclic_end": row.get("cyclic_end", ""),
                          "N_L": number(row["N_L"]), "cycles_to_a": reached_a(row)})
        except ValueError as e:
            raise DensityError(f"{path}: seed {row.get('seed')}: {e}")
    return os.path.basename(os.path.normpath(folder)), seeds


def reached_a(row):
    """cycles_to_a where the stage ended on the residual strain; None where it ran out of
    cycles (max_cycles: censored) or ended on its count of cycles (then cycles_to_a is the
    count it was told, not a measurement)."""
    if row.get("cyclic_end", "residual_strain") != "residual_strain":
        return None
    return number(row["cycles_to_a"])


def median(values):
    values = sorted(values)
    n = len(values)
    if not n:
        return None
    return values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2])


def point_rows(name, seeds):
    """The ensemble's rows of density_points.csv, one per metric."""
    d_r = [s["D_r"] for s in seeds if s["D_r"] is not None]
    e0 = [s["e0"] for s in seeds if s["e0"] is not None]
    engines = " ".join(sorted({e for s in seeds for e in s["engine"].split() if e}))
    rows = []
    for metric in METRICS:
        values = [s[metric] for s in seeds if s[metric] is not None]
        low, high, _ = ensemble.median_ci(values)
        rows.append({"ensemble": name, "metric": metric, "n_seeds": len(seeds),
                     "n_reached": len(values), "D_r_median": median(d_r),
                     "D_r_min": min(d_r, default=None), "D_r_max": max(d_r, default=None),
                     "e0_median": median(e0), "median": median(values), "ci_low": low,
                     "ci_high": high, "min": min(values, default=None),
                     "max": max(values, default=None), "engines": engines})
    return rows


def figure(points, seeds_by_ensemble, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    first = next(iter(seeds_by_ensemble))
    # each metric's medians beside the ensemble's D_r, so that neither hides the other's CI
    styles = {"N_L": ("o", "tab:blue", -0.12), "cycles_to_a": ("s", "tab:red", 0.12)}
    for metric, (marker, colour, shift) in styles.items():
        for name, seeds in seeds_by_ensemble.items():
            xs = [100 * s["D_r"] for s in seeds if s[metric] is not None and s["D_r"] is not None]
            ys = [s[metric] for s in seeds if s[metric] is not None and s["D_r"] is not None]
            ax.scatter(xs, ys, marker=marker, s=14, color=colour, alpha=0.35, linewidths=0,
                       label="each seed" if metric == "N_L" and name == first else None)
        mine = [p for p in points if p["metric"] == metric and p["median"] is not None]
        for k, p in enumerate(mine):
            x = 100 * p["D_r_median"] + shift
            err = None
            if p["ci_low"] is not None:
                err = [[p["median"] - p["ci_low"]], [p["ci_high"] - p["median"]]]
            ax.errorbar([x], [p["median"]], yerr=err, fmt=marker, color=colour, capsize=4,
                        markersize=7, label=f"{METRICS[metric]}: median, 95 % CI"
                        if k == 0 else None)
    ax.axhline(PAPER_CYCLES_TO_A, color="0.4", linestyle=":", linewidth=1)
    # Centred: the ensembles' markers sit at the ends of the axis, where a label would hide.
    ax.annotate("the paper: [a] after 10 cycles", (0.5, PAPER_CYCLES_TO_A),
                xycoords=("axes fraction", "data"), xytext=(0, 4), textcoords="offset points",
                fontsize=8, color="0.35", ha="center")
    ax.set_xlabel("relative density D_r in this law's terms (%)")
    ax.set_ylabel("cycles at CSR 0.25")
    ax.set_title("Cycles to liquefaction against relative density")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=1, frameon=True)
    fig.tight_layout()
    ensemble.save_figure(fig, path)
    plt.close(fig)


def markdown(points, seeds_by_ensemble):
    lines = ["# Cycles to liquefaction against relative density", "",
             f"{len(seeds_by_ensemble)} ensemble(s), read by `analysis/ensemble_density.py` "
             "from their `seeds.csv`. D_r is in this law's terms (its own e_max and e_min). "
             "A seed that never liquefied within the cyclic stage, or whose stage ended at "
             "`cyclic.max_cycles` before [a], has no value: `n_reached` counts the seeds "
             "that have one, and the median is over those only, so where it is below "
             "`n_seeds` the median is a lower bound. cycles_to_a counts only stages that "
             "ended on the residual strain. The CI is the bootstrap 95 % interval of the "
             "median (as `summary.csv`'s of `make ensemble`); none with fewer than 3 values.",
             "", "## Per ensemble (`density_points.csv`)", ""]
    lines += ensemble.markdown_table(POINT_COLUMNS, [[p[c] for c in POINT_COLUMNS]
                                                     for p in points])
    lines += ["", "## Per seed (`density_seeds.csv`)", ""]
    lines += ensemble.markdown_table(SEED_COLUMNS, seed_table(seeds_by_ensemble))
    lines += ["", "![N against D_r](n_dr.png)", ""]
    return "\n".join(lines)


def seed_table(seeds_by_ensemble):
    return [[name] + [s[c] for c in SEED_COLUMNS[1:]]
            for name, seeds in seeds_by_ensemble.items() for s in seeds]


def run(args):
    seeds_by_ensemble = {}
    for folder in args.ensembles:
        name, seeds = read_ensemble(folder)
        if name in seeds_by_ensemble:
            raise DensityError(f"{folder}: a second ensemble named {name}")
        seeds_by_ensemble[name] = seeds
    points = [row for name, seeds in seeds_by_ensemble.items()
              for row in point_rows(name, seeds)]
    os.makedirs(args.out, exist_ok=True)
    write_if_changed(os.path.join(args.out, "density_points.csv"),
               ensemble.csv_text(POINT_COLUMNS, [[p[c] for c in POINT_COLUMNS] for p in points]))
    write_if_changed(os.path.join(args.out, "density_seeds.csv"),
               ensemble.csv_text(SEED_COLUMNS, seed_table(seeds_by_ensemble)))
    write_if_changed(os.path.join(args.out, "n_dr.md"), markdown(points, seeds_by_ensemble))
    figure(points, seeds_by_ensemble, os.path.join(args.out, "n_dr.png"))
    return points


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("ensembles", nargs="+", help="make ensemble's output folders")
    parser.add_argument("--out", required=True, help="the folder to write the tables into")
    args = parser.parse_args()
    try:
        run(args)
    except DensityError as e:
        print(f"ensemble_density: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
