#!/usr/bin/python3
"""The study's findings over an ensemble of specimens (`make ensemble`).

    ensemble.py RUN_FOLDER ... --out FOLDER [--paper experiments/reference/paper-values.json]
                [--calibrated METRIC ...] [--density-range density-range.csv]

Reads the tables of one run folder per seed (runs/<exp>-seed<n>/tables, which `make ensemble`
leaves; the seed is the folder name's -seed<n>) and writes into FOLDER:

  seeds.csv            one row per seed: its engine version(s), grains, e0, D_r in this law's
                       terms, the cyclic stage's end, N_L, cycles to [a], [a]'s strain and tau,
                       the strains of the first three reversals after the onset, the P_s/P_r
                       medians of the zero-stress phase and of the recovery (|tau| >= 0.5
                       tau_amp after the onset), Z there, the anisotropy A (at 2 %, and at 1 and
                       3 %: _1pct, _3pct) after the first consolidation and after
                       reconsolidation at each residual state, the residual strain where each A
                       changes sign, the midpoint of [a] and [e], and each state's residual
                       strain after reconsolidation; empty where a seed lacks the phase
  summary.csv          one row per metric: n, median, the bootstrap 95 % CI of the median
                       (scipy.stats.bootstrap, percentile method, fixed random state), min, max,
                       the paper's value, kind (calibrated or predicted) and verdict
  ensemble.md          both tables and what they mean
  series/a_seed<n>.csv each seed's cyclic series (time, strain, tau, p', P_s, P_r, Z)
  stages.csv           every stage of every seed (the columns of docs/reproduction/stages.csv)
  ensemble_contacts.png   P_s, P_r and Z against strain, every seed and the ensemble's band
  ensemble_anisotropy.png A against residual strain before and after reconsolidation, every
                          seed, the median and its CI
  seeds/<exp>-seed<n>/tables/
                       each seed's tables, gzip-compressed, each series cut to its own
                       segment (what is read of it here), so that a later ensemble.py (make
                       ensemble's ENSEMBLE_WITH) can take a seed whose run folder is gone: a
                       RUN_FOLDER may be such a published seeds/<exp>-seed<n>

Units: SI and fractions (strains, P_s, P_r, D_r) in the CSV files, except the columns named
_kPa. Every file is written to a temporary and renamed. Reads only: it starts no stage.
"""
import argparse
import csv
import gzip
import io
import json
import math
import os
import re
import shutil
import sys
import tempfile
import warnings

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "pipeline", "make"))
import density_range  # noqa: E402
import publish_reproduction  # noqa: E402
import report  # noqa: E402
import seed_spread  # noqa: E402
import tables as tb  # noqa: E402
from experiment_stamps import write_if_changed  # noqa: E402

RESIDUAL_STATES = ["a", "b", "c", "d", "e"]
REVERSALS_AFTER_ONSET = 3
# A is read at 2 % of the monotonic shears (the columns without a suffix) and at 1 and 3 % (the
# columns with _1pct, _3pct): {suffix: strain}.
ANISOTROPY_STRAINS = {"": report.ANISOTROPY_STRAIN, "_1pct": 0.01, "_3pct": 0.03}
SEED_COLUMNS = (["seed", "engine", "n_grains", "e0", "D_r", "cyclic_end", "N_L", "cycles_to_a",
                 "a_strain", "a_tau_kPa"]
                + [f"reversal_strain_{k}" for k in range(1, REVERSALS_AFTER_ONSET + 1)]
                + ["Ps_zero", "Pr_zero", "Ps_recovery", "Pr_recovery", "Z_recovery"]
                + [column for suffix in ANISOTROPY_STRAINS
                   for column in ([f"A_cons{suffix}"] + [f"A_{s}{suffix}" for s in RESIDUAL_STATES]
                                  + [f"A_sign_change_strain{suffix}"])]
                + ["ae_midpoint_strain"] + [f"recon_strain_{s}" for s in RESIDUAL_STATES])
TEXT_COLUMNS = {"seed", "engine", "cyclic_end"}
# The paper's value of a metric that has none of its own: A read at 1 or 3 % is held against the
# paper's A (it names no strain of the monotonic shear).
PAPER_ALIASES = {f"{base}{suffix}": base for suffix in ANISOTROPY_STRAINS if suffix
                 for base in (["A_cons"] + [f"A_{s}" for s in RESIDUAL_STATES]
                              + ["A_sign_change_strain"])}
SUMMARY_COLUMNS = ["metric", "n", "median", "ci_low", "ci_high", "min", "max", "paper", "kind",
                   "verdict", "paper_source"]
SERIES_COLUMNS = [("time_s", "time", 1.0), ("step", "step", 1.0),
                  ("gamma_zx", "strain_zx", 1.0), ("tau_kPa", "tau", report.KPA),
                  ("p_kPa", "p", report.KPA), ("void_ratio", "void_ratio", 1.0),
                  ("P_s", "P_s", 1.0), ("P_r", "P_r", 1.0), ("Z", "coordination", 1.0)]
CONFIDENCE = 0.95
RANDOM_STATE = 43       # the bootstrap's seed: the same seeds give the same CI
RESAMPLES = 9999
MIN_SEEDS_FOR_CI = 3
BAND_BINS = 40


class EnsembleError(Exception):
    pass


# --- Reading the seeds ----------------------------------------------------------------------

def seed_of(folder):
    """The seed of a run folder named <exp>-seed<n>."""
    match = re.search(r"-seed(-?\d+)$", os.path.basename(folder.rstrip("/")))
    if not match:
        raise EnsembleError(f"{folder}: not a seed's run folder (<exp>-seed<n>)")
    return int(match.group(1))


def density_bounds(path):
    """(mean e_max, mean e_min) of a density-range.csv, or None without one."""
    if not path:
        return None
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        bounds = (float(np.mean([float(r["e_max"]) for r in rows])),
                  float(np.mean([float(r["e_min"]) for r in rows])))
    except (OSError, KeyError, ValueError) as e:
        raise EnsembleError(f"{path}: not a density range table ({e})")
    if not rows:
        raise EnsembleError(f"{path}: an empty density range table")
    return bounds


def seed_row(tables, seed, bounds=None):
    """The SEED_COLUMNS of one seed from its tables (None where it lacks what a column needs)."""
    row = {c: None for c in SEED_COLUMNS}
    row["seed"] = seed
    row["engine"] = " ".join(report.engine_versions(tables)) or None
    specimen = tables.inspect("specimen") or {}
    for state in ("consolidated", "specimen", "a"):
        info = tables.inspect(state) or {}
        if info.get("n_grains"):
            row["n_grains"] = int(info["n_grains"])
            break
    row["e0"] = specimen.get("void_ratio")
    if bounds is not None and row["e0"] is not None:
        row["D_r"] = density_range.relative_density(row["e0"], *bounds)
    summary = report.event_summary(tables, "a", "cyclic")
    if summary is not None:
        row["cyclic_end"] = summary.get("end", "cycles")
        row["cycles_to_a"] = summary.get("cycles")
    cyclic = seed_spread.cyclic_phases(tables)
    if cyclic is not None:
        for key in ("N_L", "Ps_zero", "Pr_zero", "Ps_recovery", "Pr_recovery", "Z_recovery"):
            row[key] = cyclic[key]
        for k, strain in enumerate(reversal_strains_after_onset(cyclic), start=1):
            row[f"reversal_strain_{k}"] = strain
    if tables.has("a"):
        row["a_strain"] = tables.residual_strain("a")
    a = tables.inspect("a") or {}
    if "tau" in a:
        row["a_tau_kPa"] = a["tau"] * report.KPA
    p0 = tb.reference_pressure(tables)
    for suffix, strain in ANISOTROPY_STRAINS.items():
        at_end = suffix == ""  # the 2 % columns as the report reads them
        row[f"A_cons{suffix}"] = report.monotonic_anisotropy(tables, "cons", p0, strain,
                                                             at_end)["A"]
        points = []
        for state in tables.residual_states():
            A = report.monotonic_anisotropy(tables, state, p0, strain, at_end)["A"]
            row[f"A_{state}{suffix}"] = A
            points.append((tables.residual_strain(state), A))
        crossings = report.sign_changes(points)
        row[f"A_sign_change_strain{suffix}"] = crossings[0] if crossings else None
    states = tables.residual_states()
    if "a" in states and "e" in states:
        row["ae_midpoint_strain"] = 0.5 * (tables.residual_strain("a")
                                           + tables.residual_strain("e"))
    for state in states:
        row[f"recon_strain_{state}"] = strain_after_reconsolidation(tables, state)
    return row


def strain_after_reconsolidation(tables, state):
    """The shear strain gamma_zx at the end of the state's reconsolidation, where its servo left
    it (the lineage's residual_strain stays the state's own); None without recon_<state>."""
    series = tables.series(f"recon_{state}")
    if series is None or not len(series["strain_zx"]):
        return None
    return float(series["strain_zx"][-1])


def reversal_strains_after_onset(cyclic, count=REVERSALS_AFTER_ONSET):
    """The strains (fractions) of the first `count` reversals from the half-cycle of initial
    liquefaction on (the first is the reversal that ends that half-cycle), whatever triggered
    them (tau_amp regained or the strain cap); fewer where the stage reverses fewer times after
    the onset, none where it never liquefies. cyclic: seed_spread.cyclic_phases."""
    initial = cyclic["liquefaction"]["initial"]
    if initial is None:
        return []
    strain = cyclic["rows"]["strain_zx"]
    return [float(strain[k]) for k in cyclic["liquefaction"]["reversals"] if k >= initial][:count]


def residual_points(tables, after_reconsolidation=False):
    """[(state, residual strain, A)] of the residual states that have A (at 2 %), by strain:
    the state's strain, or with after_reconsolidation its reconsolidated state's (where the
    servo left it)."""
    p0 = tb.reference_pressure(tables)
    out = []
    for state in tables.residual_states():
        A = report.monotonic_anisotropy(tables, state, p0)["A"]
        strain = strain_after_reconsolidation(tables, state) if after_reconsolidation \
            else tables.residual_strain(state)
        if A is not None and strain is not None:
            out.append((state, strain, A))
    return sorted(out, key=lambda p: p[1])


def stage_rows(tables, seed):
    """[seed] + publish_reproduction.stage_row of every checkpoint of one seed."""
    rows = []
    for state in tables.states():
        series = tables.series(state)
        own = int(np.count_nonzero(series.segment_rows(series.segments()[-1][0]))) \
            if series is not None and series.segments() else 0
        rows.append([seed] + publish_reproduction.stage_row(state, tables.lineage(state), own))
    return rows


def cyclic_series(tables):
    """The cyclic stage's rows as [(column, array)] in SERIES_COLUMNS' names and units, plus
    the cycles elapsed (report.cycle_clock); None without a cyclic stage."""
    rows = tb.cyclic_rows(tables)
    if rows is None or not len(rows["step"]):
        return None
    out = [(name, rows[source] * scale) for name, source, scale in SERIES_COLUMNS
           if source in rows]
    clock, _ = report.cycle_clock(rows)
    out.insert(2, ("cycles", clock))
    return out


# --- Statistics and verdicts ----------------------------------------------------------------

def present(values):
    """The finite numbers among values."""
    return [float(v) for v in values
            if v is not None and not isinstance(v, str) and math.isfinite(float(v))]


def median_ci(values, confidence=CONFIDENCE, random_state=RANDOM_STATE):
    """(ci_low, ci_high, note) of the median of values: the bootstrap percentile interval
    (scipy.stats.bootstrap); (None, None, why) with fewer than MIN_SEEDS_FOR_CI values, (v, v,
    why) where they are all equal."""
    values = present(values)
    if len(values) < MIN_SEEDS_FOR_CI:
        return None, None, f"n = {len(values)} < {MIN_SEEDS_FOR_CI}: no CI"
    if min(values) == max(values):
        return values[0], values[0], f"all {len(values)} values equal: the CI is the value"
    from scipy import stats
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = stats.bootstrap((np.asarray(values),), np.median, confidence_level=confidence,
                                 n_resamples=RESAMPLES, method="percentile",
                                 random_state=random_state, vectorized=True, axis=-1)
    interval = result.confidence_interval
    return float(interval.low), float(interval.high), ""


def paper_interval(entry):
    """(low, high) of a paper-values entry (None: an open end), or None where it gives no
    value."""
    if not entry:
        return None
    if "value" in entry:
        if entry["value"] is None:
            return None
        tolerance = float(entry.get("tolerance", 0.0))
        return float(entry["value"]) - tolerance, float(entry["value"]) + tolerance
    low, high = entry.get("low"), entry.get("high")
    if low is None and high is None:
        return None
    return (None if low is None else float(low)), (None if high is None else float(high))


def paper_text(entry):
    """The paper's value as the summary shows it: 0.45–0.6, −0.051, 0.45 ± 0.025, < 0, > 0."""
    interval = paper_interval(entry)
    if interval is None:
        return ""
    if entry.get("value") is not None:
        text = f"{float(entry['value']):g}"
        return text + (f" ± {float(entry['tolerance']):g}" if entry.get("tolerance") else "")
    low, high = interval
    if low is None:
        return f"< {high:g}"
    if high is None:
        return f"> {low:g}"
    return f"{low:g}–{high:g}"


def agrees(ci, interval, test="overlap"):
    """Whether the CI (low, high) agrees with the paper's interval: 'overlap' where the two
    share a value, 'within' where the whole CI lies inside it."""
    low, high = interval
    low = -math.inf if low is None else low
    high = math.inf if high is None else high
    if test == "within":
        return low <= ci[0] and ci[1] <= high
    if test != "overlap":
        raise EnsembleError(f"unknown test '{test}' (overlap or within)")
    return ci[0] <= high and low <= ci[1]


def verdict(kind, values, ci, note, entry):
    """calibrated | no paper value | no seed has it | n < 3: no CI | agreement | disagreement,
    the last two prefixed by the CI's note where the values are all equal."""
    n = len(present(values))
    if kind == "calibrated":
        return "calibrated"
    interval = paper_interval(entry)
    if interval is None:
        return "no paper value"
    if n == 0:
        return "no seed has it"
    if ci[0] is None:
        return note
    word = "agreement" if agrees(ci, interval, (entry or {}).get("test", "overlap")) \
        else "disagreement"
    return f"{note}: {word}" if note else word


def summary_rows(seed_rows, paper, calibrated):
    """One summary row (SUMMARY_COLUMNS, numbers as floats or None) per numeric seed column."""
    out = []
    metrics = paper.get("metrics", {})
    for metric in SEED_COLUMNS:
        if metric in TEXT_COLUMNS:
            continue
        values = present(row.get(metric) for row in seed_rows)
        low, high, note = median_ci(values)
        kind = "calibrated" if metric in calibrated else "predicted"
        entry = metrics.get(metric, metrics.get(PAPER_ALIASES.get(metric)))
        out.append({"metric": metric, "n": len(values),
                    "median": float(np.median(values)) if values else None,
                    "ci_low": low, "ci_high": high,
                    "min": min(values) if values else None,
                    "max": max(values) if values else None,
                    "paper": paper_text(entry), "kind": kind,
                    "verdict": verdict(kind, values, (low, high), note, entry),
                    "paper_source": (f"{entry.get('where', '')}: {entry.get('words', '')}"
                                     if entry else "")})
    return out


def band(curves, bins=BAND_BINS):
    """The ensemble's band of several curves y(x) sampled at different x: over `bins` equal
    bins of the x range they span together, each curve's median within a bin, then over the
    curves the median, min and max of those and how many curves have the bin. Returns
    (centres, median, low, high, count); bins no curve reaches hold NaN and count 0."""
    xs = [np.asarray(x, dtype=float) for x, _ in curves if len(x)]
    if not xs:
        empty = np.array([])
        return empty, empty, empty, empty, np.array([], dtype=int)
    lo = min(float(np.nanmin(x)) for x in xs)
    hi = max(float(np.nanmax(x)) for x in xs)
    if hi <= lo:
        hi = lo + 1e-12
    edges = np.linspace(lo, hi, bins + 1)
    per_curve = np.full((len(curves), bins), np.nan)
    for k, (x, y) in enumerate(curves):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        which = np.clip(np.digitize(x, edges) - 1, 0, bins - 1)
        for b in np.unique(which):
            chosen = y[which == b]
            chosen = chosen[np.isfinite(chosen)]
            if chosen.size:
                per_curve[k, b] = np.median(chosen)
    count = np.sum(np.isfinite(per_curve), axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # all-NaN bins
        median = np.nanmedian(per_curve, axis=0)
        low = np.nanmin(per_curve, axis=0)
        high = np.nanmax(per_curve, axis=0)
    return 0.5 * (edges[1:] + edges[:-1]), median, low, high, count


# --- Writing --------------------------------------------------------------------------------

def cell(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "" if math.isnan(value) else format(value, ".6g")
    return str(value)


def csv_text(header, rows):
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([cell(v) for v in row])
    return buffer.getvalue()


def markdown_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(cell(v).replace("|", "\\|") or "–" for v in row) + " |")
    return lines


def save_figure(fig, path):
    tmp = path + ".tmp"
    fig.savefig(tmp, dpi=150, format="png")
    os.replace(tmp, path)


def contacts_figure(curves_by_seed, path):
    """P_s, P_r and Z against gamma: every seed thin, the ensemble's median and min–max band."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(7, 9), sharex=True, constrained_layout=True)
    for ax, (column, label, scale) in zip(axes, (("P_s", "P_s (%)", 100.0),
                                                 ("P_r", "P_r (%)", 100.0),
                                                 ("Z", "Z = 2C/N", 1.0))):
        curves = []
        for seed, series in curves_by_seed:
            x, y = series["gamma_zx"] * 100.0, series[column] * scale
            ax.plot(x, y, lw=0.5, alpha=0.45, label=f"seed {seed}")
            curves.append((x, y))
        centres, median, low, high, count = band(curves)
        ok = count > 0
        ax.fill_between(centres[ok], low[ok], high[ok], color="0.6", alpha=0.35,
                        label="ensemble min–max of the seeds' bin medians")
        ax.plot(centres[ok], median[ok], color="black", lw=1.6, label="ensemble median")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best", ncol=2)
    axes[-1].set_xlabel("shear strain γ_zx (%)")
    fig.suptitle(f"Cyclic shear, {len(curves_by_seed)} seeds: sliding, rolling, coordination "
                 "(Figs 5–6)", fontsize=10)
    save_figure(fig, path)
    plt.close(fig)


def anisotropy_panel(ax, points_by_seed, summary, xlabel):
    """One panel of anisotropy_figure: every seed's states joined by strain, and per state the
    median over the seeds at its median strain, with the bootstrap CI (or the min–max where n
    is too small for one)."""
    for seed, points in points_by_seed:
        if points:
            ax.plot([p[1] * 100 for p in points], [p[2] for p in points], "o-", lw=0.7,
                    ms=3, alpha=0.6, label=f"seed {seed}")
    by_metric = {row["metric"]: row for row in summary}
    labelled = False
    for state in RESIDUAL_STATES:
        row = by_metric.get(f"A_{state}")
        strains = [p[1] for _, points in points_by_seed for p in points if p[0] == state]
        if not row or row["median"] is None or not strains:
            continue
        low, high = (row["ci_low"], row["ci_high"]) if row["ci_low"] is not None \
            else (row["min"], row["max"])
        x = float(np.median(strains)) * 100
        ax.errorbar([x], [row["median"]], yerr=[[row["median"] - low], [high - row["median"]]],
                    fmt="s", color="black", ms=6, capsize=4, zorder=5,
                    label=None if labelled else
                    "median over the seeds, 95 % CI (min–max where n < 3)")
        ax.annotate(f"[{state}]", (x, row["median"]), textcoords="offset points",
                    xytext=(6, 6), fontsize=8)
        labelled = True
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel(xlabel)
    ax.grid(alpha=0.3)


def anisotropy_figure(points_by_seed, recon_points_by_seed, summary, path):
    """A (at 2 %) against the residual strain, before reconsolidation (the state's strain) and
    after it (where the reconsolidation's servo left it), side by side."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True, constrained_layout=True)
    anisotropy_panel(axes[0], points_by_seed, summary,
                     "residual strain at the state, before reconsolidation (%)")
    anisotropy_panel(axes[1], recon_points_by_seed, summary,
                     "residual strain after reconsolidation (%)")
    axes[0].set_ylabel("A = (τ₊ + τ₋)/p′₀ at ±2 % after reconsolidation")
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Anisotropy against residual strain, {len(points_by_seed)} seeds (Fig. 8)",
                 fontsize=10)
    save_figure(fig, path)
    plt.close(fig)


def markdown(seed_rows, summary, stages, calibrated, paper_path, ends):
    engines = sorted({e for r in seed_rows for e in (r["engine"] or "").split()})
    seeds = [r["seed"] for r in seed_rows]
    lines = ["# The findings over an ensemble of specimens", "",
             f"{len(seed_rows)} seeds ({', '.join(map(str, seeds))}) of one experiment, each "
             "its whole DAG from its own specimen (numerics.seed), read by "
             "`analysis/ensemble.py` from the seeds' tables. Engine"
             f"{'s' if len(engines) != 1 else ''}: " + (", ".join(f"`{e}`" for e in engines)
                                                         or "unknown") +
             (" — **more than one engine made these seeds**: their spread mixes engines."
              if len(engines) > 1 else "."), "",
             "The cyclic stage's end (its summary's `end`), per seed: " +
             ", ".join(f"seed {s}: {e or 'no cyclic stage'}" for s, e in ends) +
             " (`cycles`: τ = 0 after cyclic.cycles; `residual_strain`: τ = 0 past "
             "cyclic.end_strain after initial liquefaction; `max_cycles`: the residual strain "
             "was not reached within cyclic.max_cycles).", ""]
    if stages:
        starts = [r[6] for r in stages if r[6]]
        ends_utc = [r[7] for r in stages if r[7]]
        wall = sum(float(r[4]) for r in stages if r[4] is not None)
        if starts and ends_utc:
            import stage_timeline
            span = stage_timeline.utc(max(ends_utc)) - stage_timeline.utc(min(starts))
            lines += [f"Stage time of the ensemble: {wall:.0f} s over {len(stages)} stages; "
                      f"first start to last end {span:.0f} s (`stages.csv`).", ""]
    lines += ["## Per seed (`seeds.csv`)", "",
              "Fractions for strains, P_s, P_r and D_r; τ in kPa. N_L: cycles to initial "
              "liquefaction (p′ < 0.05 p′₀); cycles_to_a: the cyclic stage's completed cycles; "
              "a_strain, a_tau_kPa: [a]'s residual strain and τ; Ps/Pr_zero: medians over the "
              "zero-stress phase (|τ| < 0.1 τ_amp after the onset); Ps/Pr/Z_recovery: medians "
              "where |τ| ≥ 0.5 τ_amp again after the onset; reversal_strain_1..3: the strains "
              "of the first three reversals from the half-cycle of the onset on, whatever "
              "triggered them (τ_amp or the strain cap); A = (τ₊ + τ₋)/p′₀ at ±2 % of the "
              "monotonic shears (at their end where they stop short) after the first "
              "consolidation (cons) and after reconsolidation at each state, and at ±1 % and "
              "±3 % (the columns _1pct, _3pct; empty where the shears stop short); "
              "A_sign_change_strain(_1pct, _3pct): the first residual strain where that A "
              "changes sign (analysis/report.py's definitions); ae_midpoint_strain: the "
              "midpoint of [a]'s and [e]'s residual strains, beside which the paper sets the "
              "sign change; recon_strain_a..e: the residual strain after the state's "
              "reconsolidation (the servo moves it). D_r is in this law's e_max and e_min "
              "(make density-range); empty where the experiment has no density range. Empty: "
              "the seed lacks the phase or the state.", ""]
    lines += markdown_table(SEED_COLUMNS, [[r[c] for c in SEED_COLUMNS] for r in seed_rows])
    lines += ["", "## Over the seeds (`summary.csv`)", "",
              f"median and its {CONFIDENCE * 100:.0f} % CI: `scipy.stats.bootstrap` of the "
              f"median over the seeds, percentile method, {RESAMPLES} resamples, random state "
              f"{RANDOM_STATE}; no CI with fewer than {MIN_SEEDS_FOR_CI} seeds. The paper's "
              f"values and their words are in `{paper_path}`. **kind**: `calibrated` for "
              f"{', '.join(calibrated) or 'no metric'} (set by the calibration: never scored), "
              "`predicted` for the others; A read at ±1 % and ±3 % is held against the "
              "paper's A (it names no strain of the monotonic shear). **verdict** of a "
              "predicted row: agreement where the "
              "CI and the paper's interval share a value (a point value: the CI contains it, "
              "widened by the tolerance the file names for approximate words), for a claim of "
              "sign (< 0, > 0) only where the whole CI lies on that side; disagreement "
              "otherwise; `no paper value` where the paper gives none.", ""]
    lines += markdown_table(SUMMARY_COLUMNS[:-1],
                            [[r[c] for c in SUMMARY_COLUMNS[:-1]] for r in summary])
    lines += ["", "## Figures", "",
              "![P_s, P_r and Z against strain](ensemble_contacts.png)", "",
              "P_s, P_r and Z against γ over each seed's cyclic stage; the band is the min–max "
              f"over the seeds of each seed's median in {BAND_BINS} equal strain bins, the line "
              "their median.", "",
              "![A against residual strain](ensemble_anisotropy.png)", "",
              "A (at ±2 %) after reconsolidation against the state's residual strain before "
              "reconsolidation (left) and after it (right: where the servo left it), every "
              "seed; the squares are the median over the seeds at the states' median strain, "
              "with the CI of summary.csv.", "",
              "Each seed's cyclic series is `series/a_seed<n>.csv` (time_s, step, cycles, "
              "gamma_zx, tau_kPa, p_kPa, void_ratio, P_s, P_r, Z), from which every number "
              "above can be recomputed."]
    return "\n".join(lines) + "\n"


def load_paper(path):
    try:
        with open(path, encoding="utf-8") as f:
            paper = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise EnsembleError(f"{path}: {e}")
    if not isinstance(paper, dict) or not isinstance(paper.get("metrics"), dict):
        raise EnsembleError(f"{path}: needs an object 'metrics' of the paper's values")
    for metric, entry in paper["metrics"].items():
        if entry.get("test", "overlap") not in ("overlap", "within"):
            raise EnsembleError(f"{path}: {metric}: 'test' must be overlap or within")
        try:
            paper_interval(entry)
        except (TypeError, ValueError):
            raise EnsembleError(f"{path}: {metric}: value, tolerance, low and high must be "
                                "numbers")
    return paper


def run(args):
    paper = load_paper(args.paper)
    calibrated = args.calibrated if args.calibrated is not None else paper.get("calibrated", [])
    known = set(SEED_COLUMNS) - TEXT_COLUMNS
    unknown = [m for m in calibrated if m not in known]
    if unknown:
        raise EnsembleError(f"--calibrated: no metric {', '.join(unknown)} (metrics: "
                            f"{', '.join(c for c in SEED_COLUMNS if c in known)})")
    bounds = density_bounds(args.density_range)
    seeds = []
    for folder in args.runs:
        seed = seed_of(folder)
        tables_folder = os.path.join(folder, "tables")
        if not os.path.isdir(tables_folder) or not tb.Tables(tables_folder).states():
            raise EnsembleError(f"{tables_folder} is missing or empty: run make ensemble (or "
                                f"make figures EXP={os.path.basename(folder.rstrip('/'))})")
        seeds.append((seed, tb.Tables(tables_folder), folder))
    if len({s for s, _, _ in seeds}) != len(seeds):
        raise EnsembleError("two run folders have the same seed")
    # In seed order, whichever folders they come from (ENSEMBLE_WITH's published ones too).
    seeds.sort(key=lambda entry: entry[0])
    seed_rows = [seed_row(t, s, bounds) for s, t, _ in seeds]
    summary = summary_rows(seed_rows, paper, calibrated)
    stages = [row for s, t, _ in seeds for row in stage_rows(t, s)]

    out = args.out
    os.makedirs(os.path.join(out, "series"), exist_ok=True)
    write_if_changed(os.path.join(out, "seeds.csv"),
                     csv_text(SEED_COLUMNS, [[r[c] for c in SEED_COLUMNS] for r in seed_rows]))
    write_if_changed(os.path.join(out, "summary.csv"),
                     csv_text(SUMMARY_COLUMNS, [[r[c] for c in SUMMARY_COLUMNS]
                                                for r in summary]))
    write_if_changed(os.path.join(out, "stages.csv"),
                     csv_text(["seed"] + publish_reproduction.STAGE_COLUMNS, stages))
    curves = []
    for seed, t, _ in seeds:
        series = cyclic_series(t)
        if series is None:
            continue
        columns = [name for name, _ in series]
        rows = zip(*[values for _, values in series])
        write_if_changed(os.path.join(out, "series", f"a_seed{seed}.csv"),
                         csv_text(columns, ([float(v) for v in r] for r in rows)))
        curves.append((seed, dict(series)))
    if curves:
        contacts_figure(curves, os.path.join(out, "ensemble_contacts.png"))
    anisotropy_figure([(s, residual_points(t)) for s, t, _ in seeds],
                      [(s, residual_points(t, after_reconsolidation=True)) for s, t, _ in seeds],
                      summary, os.path.join(out, "ensemble_anisotropy.png"))
    keep_tables([folder for _, _, folder in seeds], out)
    ends = [(r["seed"], r["cyclic_end"]) for r in seed_rows]
    repository = os.path.abspath(os.path.join(HERE, ".."))
    shown = os.path.abspath(args.paper)
    if shown.startswith(repository + os.sep):
        shown = os.path.relpath(shown, repository)  # the file as the repository names it
    write_if_changed(os.path.join(out, "ensemble.md"),
                     markdown(seed_rows, summary, stages, calibrated, shown, ends))
    return len(seed_rows)


def kept_text(path):
    """The text ensemble.py keeps of one table file: a series table's own (last) segment, which
    is all that the tables read of it, or the whole file."""
    if path.endswith(".series.csv") or path.endswith(".series.csv.gz"):
        header, own = publish_reproduction.own_segment_rows(path)
        if own:
            buffer = io.StringIO()
            writer = csv.writer(buffer, lineterminator="\n")
            writer.writerow(header)
            writer.writerows(own)
            return buffer.getvalue()
    with tb.open_text(path) as f:
        return f.read()


def keep_tables(folders, out):
    """Each seed's tables into out/seeds/<folder name>/tables/, gzip-compressed (no time stamp,
    so the same tables give the same bytes) and every series cut to its own segment: a later
    ensemble.py reads them as it reads a run's (tables.py opens the .gz). Each seed's folder is
    written beside it and renamed, so a failure leaves the previous copy whole; a folder that
    is that copy already is left as it is."""
    root = os.path.join(out, "seeds")
    os.makedirs(root, exist_ok=True)
    for folder in folders:
        name = os.path.basename(folder.rstrip("/"))
        target = os.path.join(root, name)
        if os.path.realpath(folder) == os.path.realpath(target):
            continue
        staging = tempfile.mkdtemp(prefix=f".{name}.", dir=root)
        try:
            os.makedirs(os.path.join(staging, "tables"))
            source = os.path.join(folder, "tables")
            for entry in sorted(os.listdir(source)):
                path = os.path.join(source, entry)
                if not os.path.isfile(path) or entry.endswith(".tmp"):
                    continue
                kept = entry if entry.endswith(".gz") else entry + ".gz"
                data = kept_text(path).encode("utf-8")
                with open(os.path.join(staging, "tables", kept), "wb") as raw:
                    with gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as f:
                        f.write(data)
            if os.path.isdir(target):
                shutil.rmtree(target)
            os.replace(staging, target)
        finally:
            if os.path.isdir(staging):
                shutil.rmtree(staging)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="the seeds' run folders, runs/<exp>-seed<n>, or "
                        "seeds/<exp>-seed<n> of an earlier output")
    parser.add_argument("--out", required=True, help="the folder to write the tables into")
    parser.add_argument("--paper", default=os.path.join(HERE, "..", "experiments", "reference",
                                                        "paper-values.json"),
                        help="the paper's values (default experiments/reference/paper-values.json)")
    parser.add_argument("--calibrated", nargs="*", metavar="METRIC",
                        help="the calibrated metrics (default: the paper-values file's list)")
    parser.add_argument("--density-range", help="density-range.csv of the experiment (make "
                        "density-range): D_r in this law's terms")
    args = parser.parse_args()
    try:
        n = run(args)
    except EnsembleError as e:
        print(f"ensemble.py: error: {e}", file=sys.stderr)
        return 1
    print(f"ensemble.py: wrote {args.out} ({n} seeds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
