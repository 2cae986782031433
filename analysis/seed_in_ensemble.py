"""Where one seed's run sits in its ensemble: the report's section of it (report.py --ensemble).

A headline run is one specimen, chosen in advance (the ensemble's first seed, the one whose
monotonic shears run to the full strain for the figures). Its figures show one trajectory; this
section says, metric by metric, how that trajectory compares with the ensemble's seeds: its
value, its rank among them and the ensemble's median with its bootstrap 95 % CI, read from the
make ensemble folder (seeds.csv, summary.csv). Reads only.
"""
import csv
import math
import os
import re

# The findings the section lists, in the report's order: (metric, what it is, unit).
METRICS = [
    ("e0", "void ratio after generation", "ratio"),
    ("D_r", "relative density in this law's terms", "percent"),
    ("N_L", "cycles to initial liquefaction", "cycles"),
    ("cycles_to_a", "cycles to [a]", "cycles"),
    ("a_strain", "residual strain of [a]", "percent"),
    ("Ps_zero", "P_s, zero-stress phase", "percent"),
    ("Pr_zero", "P_r, zero-stress phase", "percent"),
    ("Ps_recovery", "P_s, recovery", "percent"),
    ("Pr_recovery", "P_r, recovery", "percent"),
    ("Z_recovery", "Z, recovery", "number"),
    ("A_cons", "A after the first consolidation", "number"),
    ("A_a", "A at [a]", "number"),
    ("A_b", "A at [b]", "number"),
    ("A_c", "A at [c]", "number"),
    ("A_d", "A at [d]", "number"),
    ("A_e", "A at [e]", "number"),
    ("A_sign_change_strain", "residual strain where A changes sign", "percent"),
]


class SeedInEnsembleError(Exception):
    pass


def seed_of_experiment(name):
    """The seed of an experiment named <exp>-seed<n>, else None."""
    match = re.search(r"-seed(-?\d+)$", name or "")
    return int(match.group(1)) if match else None


def number(text):
    """A CSV cell as a float; None where empty or not finite."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def read_rows(path):
    if not os.path.exists(path):
        raise SeedInEnsembleError(f"{path}: no such file (run make ensemble first)")
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def rank(value, values):
    """(rank, n): 1 for the lowest of the values; ties share the lower rank."""
    return 1 + sum(1 for v in values if v < value), len(values)


def shown(value, unit):
    if value is None:
        return "–"
    if unit == "percent":
        return f"{100.0 * value:+.2f} %" if value < 0 else f"{100.0 * value:.2f} %"
    if unit == "cycles":
        return f"{value:.2f}"
    if unit == "ratio":
        return f"{value:.4f}"
    return f"{value:+.3f}"


def rows_for(seed, seed_rows, summary):
    """[(metric, label, seed value, (rank, n) or None, median, ci_low, ci_high, unit)]."""
    own = [r for r in seed_rows if str(r.get("seed")) == str(seed)]
    if not own:
        raise SeedInEnsembleError(f"seed {seed} is not in the ensemble's seeds.csv (seeds "
                                  f"{', '.join(r.get('seed', '?') for r in seed_rows)})")
    own = own[0]
    by_metric = {r["metric"]: r for r in summary}
    out = []
    for metric, label, unit in METRICS:
        value = number(own.get(metric))
        values = [v for v in (number(r.get(metric)) for r in seed_rows) if v is not None]
        entry = by_metric.get(metric, {})
        out.append((metric, label, value, rank(value, values) if value is not None else None,
                    number(entry.get("median")), number(entry.get("ci_low")),
                    number(entry.get("ci_high")), unit))
    return out, own


def section(folder, seed, engines):
    """The report's lines on where `seed` sits in the make ensemble output `folder`; engines:
    the engine versions of the report's own run (its provenance)."""
    seed_rows = read_rows(os.path.join(folder, "seeds.csv"))
    summary = read_rows(os.path.join(folder, "summary.csv"))
    rows, own = rows_for(seed, seed_rows, summary)
    lines = ["## This specimen in its ensemble", "",
             f"This run is seed {seed} of the ensemble in `{folder}` ({len(seed_rows)} seeds of "
             "the same settings, `make ensemble`): the seed chosen in advance for the figures, "
             "not the one that looks best. Each finding is this seed's value, its rank among "
             "the seeds (1 = the lowest) and the ensemble's median with its bootstrap 95 % CI; "
             "a finding holds for the study when the ensemble's interval says so, not when this "
             "one trajectory does.", ""]
    row_engine = own.get("engine", "")
    if engines and row_engine and row_engine not in engines:
        lines += [f"**Not this run's engine:** the ensemble's row of seed {seed} was made by "
                  f"`{row_engine}`, this report's run by " + ", ".join(f"`{e}`" for e in engines)
                  + ". The rank compares another trajectory of the same settings.", ""]
    lines += ["| finding | this seed | rank | ensemble median [95 % CI] |", "|---|---|---|---|"]
    for metric, label, value, place, median, low, high, unit in rows:
        rank_text = f"{place[0]} of {place[1]}" if place else "–"
        interval = (f"{shown(median, unit)} [{shown(low, unit)}, {shown(high, unit)}]"
                    if median is not None else "–")
        lines.append(f"| {label} (`{metric}`) | {shown(value, unit)} | {rank_text} | "
                     f"{interval} |")
    lines.append("")
    return lines
