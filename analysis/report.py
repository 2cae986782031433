#!/usr/bin/python3
"""The experiment's report: runs/<exp>/report.md, numbers beside the paper's, figures embedded.

    report.py --tables runs/<exp>/tables --figures runs/<exp>/figures --out runs/<exp>/report.md
              [--experiment NAME]

Reads only the tools' tables (tables.py) and figures.py's index.json. Works on a partial run:
what is missing is listed, and every number that needs it says so instead.
"""

import argparse
import csv
import json
import math
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.append(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "pipeline", "make"))
import dag_checkpoints  # noqa: E402
import density_range  # noqa: E402
import seed_in_ensemble  # noqa: E402
import tables as tb  # noqa: E402

PAPER_BRANCHES = ["b", "c", "d", "e"]
PAPER_RESIDUAL_PERCENT = {"a": -5.1, "b": -3.0, "c": -2.0, "d": -1.0, "e": 2.8}
PAPER_ANISOTROPY = {
    "a": "pronounced: positive direction degrades, negative hardens",
    "b": "weaker than [a]",
    "c": "nearly isotropic",
    "d": "reversed",
    "e": "reversed, intensified",
}
LIQUEFACTION_RATIO = 0.05   # initial liquefaction: p' < 0.05 p'_0 (physics.md 4.2)
DOUBLE_AMPLITUDE = 0.075    # double-amplitude shear strain criterion
ZERO_STRESS_RATIO = 0.1     # zero-stress phase: |tau| < 0.1 tau_amp
RECOVERED_RATIO = 0.5       # recovered after liquefaction: |tau| >= 0.5 tau_amp
ANISOTROPY_STRAIN = 0.02    # strain at which the two monotonic directions are compared
A_SIGN_CHANGE_STRAINS = (0.01, 0.02, 0.03)  # the strains the sign change is also read at

KPA = 1e-3


def pct(value, digits=2, signed=True):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value * 100:{'+' if signed else ''}.{digits}f} %"


def num(value, fmt=".3f"):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return format(value, fmt)


def span(values, scale=1.0, fmt=".1f", unit=""):
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return "– (no samples)"
    lo, hi, mid = values.min() * scale, values.max() * scale, np.median(values) * scale
    return f"{lo:{fmt}}–{hi:{fmt}}{unit} (median {mid:{fmt}}{unit}, {values.size} samples)"


def event_summary(tables, state, stage):
    doc = tables.lineage(state)
    for event in reversed(doc.get("events", []) if doc else []):
        if event.get("stage") == stage:
            return event.get("summary") or {}
    return None


def end_words(summary):
    """How the cyclic stage ended (its summary's `end`), in words; engines before cyclic.end
    recorded none and ended on the count of cycles."""
    end = summary.get("end", "cycles")
    if end == "residual_strain":
        return (f"τ = 0 past γ = {100 * summary.get('end_strain_target', float('nan')):.1f} % "
                "after initial liquefaction, cyclic.end 'residual_strain'")
    if end == "max_cycles":
        return ("cyclic.max_cycles, before τ = 0 past cyclic.end_strain "
                f"({100 * summary.get('end_strain_target', float('nan')):.1f} %) was reached")
    if end == "liquefaction":
        return "initial liquefaction, cyclic.stop_at_liquefaction"
    return "the count of cycles, cyclic.end 'cycles'"


def findings_engine(text):
    """The engine whose run a findings file scores: the first `engine `<version>`` it names
    in its opening paragraph (None where it names none)."""
    head = text.split("\n\n", 1)[0]
    match = re.search(r"engine `([0-9a-f]{7,40}(?:-dirty)?)`", head)
    return match.group(1) if match else None


def engine_versions(tables):
    """The engine versions that ran the stages of every state's lineage, in order of first use."""
    seen = []
    for state in tables.states():
        doc = tables.lineage(state) or {}
        for event in doc.get("events") or []:
            version = event.get("engine_version")
            if version and version not in seen:
                seen.append(version)
    return seen


def cycle_clock(rows):
    """Cycles elapsed at every sample: reversal k (1-based) is k/2 cycles, linear in step in
    between (the first quarter runs from the start to the first reversal). The stage loads
    towards +tau_amp first, so two reversals make one cycle."""
    reversals = tb.reversal_indices(rows["strain_zx"])
    steps = rows["step"]
    knots_step = [steps[0]] + [steps[k] for k in reversals]
    knots_cycles = [0.0] + [0.5 * (k + 1) for k in range(len(reversals))]
    clock = np.interp(steps, knots_step, knots_cycles)
    if reversals and len(steps) > reversals[-1] + 1:
        # After the last reversal: the final unloading to tau = 0 (a quarter cycle at most).
        last = reversals[-1]
        tail = np.arange(last, len(steps))
        width = max(steps[-1] - steps[last], 1)
        clock[tail] = knots_cycles[-1] + 0.25 * (steps[tail] - steps[last]) / width
    return clock, reversals


def onset_cycles(reversal_steps, onset_step, start_step=0):
    """Cycles to an event at onset_step of a stage that started at start_step and reversed at
    reversal_steps before it: half a cycle per reversal, plus half a cycle times the share of
    the current half-cycle done, in steps against the previous half-cycle's (1 at most). The
    share is read against the half-cycle before, not the one the event falls in, so that the
    count depends on nothing after the event (a rate that changes there, for one)."""
    count = len(reversal_steps)
    if count == 0:
        return 0.0
    previous = reversal_steps[-1] - (reversal_steps[-2] if count >= 2 else start_step)
    share = min(1.0, (onset_step - reversal_steps[-1]) / previous) if previous > 0 else 1.0
    return 0.5 * count + 0.5 * share


def engine_onset_step(tables):
    """The step at which the cyclic stage found initial liquefaction, where its summary says
    (liquefied_rate_step, written where cyclic.liquefied_strain_rate is set: its first check
    with p' < 0.05 p'0, before the change of rate there moves p' by the dashpots' part), else
    None."""
    summary = event_summary(tables, "a", "cyclic") or {}
    step = summary.get("liquefied_rate_step")
    return int(step) if isinstance(step, (int, float)) and step >= 0 else None


def liquefaction(rows, p0, onset_step=None):
    """First sample with p' < 0.05 p'0 (or, with onset_step, the stage's own, the first sample
    at or after it) and first with double-amplitude strain >= 7.5 % (over the current and
    previous half-cycle), with the cycles elapsed at each; initial_cycles, N_L, by
    onset_cycles (it depends on nothing after the onset)."""
    clock, reversals = cycle_clock(rows)
    out = {"clock": clock, "reversals": reversals}
    if onset_step is not None:
        at = np.nonzero(rows["step"] >= onset_step)[0]
    else:
        at = np.nonzero(rows["p"] < LIQUEFACTION_RATIO * p0)[0]
    out["initial"] = int(at[0]) if at.size else None
    out["initial_cycles"] = None
    if out["initial"] is not None:
        step = onset_step if onset_step is not None else rows["step"][out["initial"]]
        out["initial_cycles"] = onset_cycles(
            [float(rows["step"][k]) for k in reversals if rows["step"][k] < step], float(step),
            float(rows["step"][0]))
    out["min_p_ratio"] = float(np.min(rows["p"]) / p0)
    gamma = rows["strain_zx"]
    bounds = [0] + list(reversals)
    da = np.zeros_like(gamma)
    for k in range(len(gamma)):
        # Window: from the reversal two before sample k (the start of the previous half-cycle).
        before = [b for b in bounds if b <= k]
        start = before[-2] if len(before) >= 2 else 0
        da[k] = gamma[start : k + 1].max() - gamma[start : k + 1].min()
    reached = np.nonzero(da >= DOUBLE_AMPLITUDE)[0]
    out["double_amplitude"] = int(reached[0]) if reached.size else None
    out["max_double_amplitude"] = float(da.max()) if da.size else None
    return out


def phases(rows, p0, amplitude, liq):
    """Masks of the zero-stress and stress-recovery phases over the analysed window: after
    initial liquefaction if it happened, else the last two cycles."""
    n = len(rows["tau"])
    reversals = liq["reversals"]
    if liq["initial"] is not None:
        start, window = liq["initial"], "after initial liquefaction (p′ < 0.05 p′₀)"
    elif len(reversals) >= 4:
        start, window = reversals[-4], "the last two cycles (no initial liquefaction reached)"
    else:
        start, window = 0, "the whole cyclic stage (fewer than two cycles, no liquefaction)"
    in_window = np.arange(n) >= start
    tau = rows["tau"]
    zero = in_window & (np.abs(tau) < ZERO_STRESS_RATIO * amplitude)
    growing = np.zeros(n, dtype=bool)
    growing[1:] = tau[1:] * np.diff(tau) > 0  # |tau| increasing: stress being recovered
    recovery = in_window & ~zero & growing
    # Entries into and exits from the zero-stress phase (sample before / after a run).
    entries, exits = [], []
    for k in range(1, n):
        if zero[k] and not zero[k - 1] and in_window[k - 1]:
            entries.append(k - 1)
        if zero[k - 1] and not zero[k]:
            exits.append(k)
    # Stress carried again after initial liquefaction: the samples the fidelity criteria read.
    recovered = np.zeros(n, dtype=bool)
    if liq["initial"] is not None:
        recovered = in_window & (np.abs(tau) >= RECOVERED_RATIO * amplitude)
    return {"window": window, "zero": zero, "recovery": recovery, "entries": entries,
            "exits": exits, "recovered": recovered}


def last_zero_stress_range(strain, zero):
    """(strain at its first sample, strain at its last) of the last run of consecutive
    zero-stress samples that ends before the series does (the final unloading to tau = 0 at
    [a] is no range), or None."""
    end = len(zero) - 1
    while end >= 0 and zero[end]:
        end -= 1  # the run that reaches the last sample: the final unloading
    while end >= 0 and not zero[end]:
        end -= 1
    if end < 0:
        return None
    start = end
    while start > 0 and zero[start - 1]:
        start -= 1
    return float(strain[start]), float(strain[end])


def monotonic_anisotropy(tables, base, p0, strain=ANISOTROPY_STRAIN, at_end=True):
    """tau at +`strain` (2 %) of positive shear, tau at -`strain` of negative shear, and A =
    (tau_pos + tau_neg)/p'0: A < 0 when the negative direction is the stronger (the paper's
    [a]), > 0 when the positive is. Where a stage stops short of the strain: with at_end, tau at
    its end; without, None unless it ends within 0.1 % of the strain (a stage stopped at it)."""
    result = {"tau_pos": None, "tau_neg": None, "A": None, "strain_note": ""}
    for direction, sign in (("pos", 1.0), ("neg", -1.0)):
        series = tables.series(f"mono_{base}_{direction}")
        if series is None:
            continue
        mask = series.last_segment(prefix="monotonic")
        if mask is None:
            continue
        rows = series.rows(mask)
        value = tb.value_at_strain(rows["strain_zx"], rows["tau"], sign * strain)
        if value is None:
            if not at_end and sign * float(rows["strain_zx"][-1]) < (1.0 - 1e-3) * strain:
                continue
            value = float(rows["tau"][-1])
            result["strain_note"] = f" (at the end, γ = {pct(rows['strain_zx'][-1])})"
        result["tau_" + direction] = value
    if result["tau_pos"] is not None and result["tau_neg"] is not None and p0:
        result["A"] = (result["tau_pos"] + result["tau_neg"]) / p0
    return result


STIFFNESS_STRAIN = 1e-3  # secant over the first 0.1 % of monotonic shear


def initial_shear_stiffness(rows, sign):
    """Secant shear stiffness (Pa) dtau/dgamma from the start of a monotonic stage to
    |gamma| = STIFFNESS_STRAIN in the direction `sign`, both taken from the start's values; None
    if the stage does not get there."""
    gamma0, tau0 = float(rows["strain_zx"][0]), float(rows["tau"][0])
    tau = tb.value_at_strain(np.asarray(rows["strain_zx"]) - gamma0, rows["tau"],
                             sign * STIFFNESS_STRAIN)
    return None if tau is None else (tau - tau0) / (sign * STIFFNESS_STRAIN)


def sign_changes(points):
    """Residual strains where a quantity changes sign, by linear interpolation between
    neighbouring states sorted by residual strain. points: [(strain, value)]."""
    points = sorted((s, v) for s, v in points if s is not None and v is not None)
    crossings = []
    for (s0, v0), (s1, v1) in zip(points, points[1:]):
        if v0 == 0:
            crossings.append(s0)
        elif v0 * v1 < 0:
            crossings.append(s0 + (s1 - s0) * v0 / (v0 - v1))
    return crossings


# numerics.energy_closure_warning's default: above it, a stage warns in its log.


def dashpot_share(rows, mask):
    """The dashpots' share of the stress over the samples of `mask`: sum |tau_viscous| / sum
    |tau| and sum |p_viscous| / sum p' (sums, so that samples near tau = 0 weigh little);
    None for a series without the viscous columns or an empty phase."""
    if "tau_viscous" not in rows or "p_viscous" not in rows or not np.any(mask):
        return None
    tau = float(np.sum(np.abs(rows["tau"][mask])))
    p = float(np.sum(np.abs(rows["p"][mask])))
    return (float(np.sum(np.abs(rows["tau_viscous"][mask]))) / tau if tau > 0 else None,
            float(np.sum(np.abs(rows["p_viscous"][mask]))) / p if p > 0 else None)


def share_text(share):
    if share is None:
        return "– (no viscous columns in the series)"
    def one(x):
        if x is None:
            return "–"
        return f"{100 * x:.1f} %" if 100 * x >= 0.1 else f"{100 * x:.1g} %"
    return " / ".join(one(x) for x in share)


def stage_record(tables, state):
    """The stage that wrote `state`: kind, stage, steps, wall_s, energy_closure (from the last
    provenance event) and the largest inertial number of its own series segment."""
    doc = tables.lineage(state) or {}
    event = (doc.get("events") or [{}])[-1]
    summary = event.get("summary") or {}
    max_inertial = closure_j = None
    series = tables.series(state)
    if series is not None and len(series.segments()):
        mask = series.segment_rows(series.segments()[-1][0])
        values = series["inertial_number"][mask]
        values = values[np.isfinite(values)]
        if values.size:
            max_inertial = float(values.max())
        closure_j = absolute_closure(series, mask)
    return {"kind": doc.get("kind", "?"), "stage": event.get("stage", "?"),
            "steps": event.get("steps"), "wall_s": event.get("wall_s"),
            "energy_closure": summary.get("energy_closure"), "closure_j": closure_j,
            "max_inertial": max_inertial,
            # The stage's own limit, as its resolved configuration gave it.
            "closure_warning": (event.get("numerics") or {}).get("energy_closure_warning")}


ENERGY_COLUMNS = ("kinetic_energy", "strain_energy", "boundary_work", "slip_heat",
                  "rolling_heat", "damping_heat")


def absolute_closure(rows, mask):
    """Delta(kinetic + strain) + Delta(heat) - Delta(boundary work) in J between the first and
    the last sample of `mask` (the numerator of the relative closure); None without the
    columns or with fewer than two samples."""
    if any(c not in rows.columns for c in ENERGY_COLUMNS) or np.count_nonzero(mask) < 2:
        return None
    first, last = np.flatnonzero(mask)[[0, -1]]
    delta = {c: float(rows[c][last] - rows[c][first]) for c in ENERGY_COLUMNS}
    return (delta["kinetic_energy"] + delta["strain_energy"] + delta["slip_heat"]
            + delta["rolling_heat"] + delta["damping_heat"] - delta["boundary_work"])


def dominant_arc(histogram):
    """Paper-angle arc (degrees) of contiguous bins around the fullest one that hold more than
    the isotropic share, with the two centrally symmetric halves folded together; the opposite
    arc is the same +180 degrees. Returns (start, end) with 0 <= start < 180."""
    fraction = histogram["fraction_paper_angle"]
    width = float(histogram["bin_deg_hi"][0] - histogram["bin_deg_lo"][0])
    half = len(fraction) // 2
    folded = fraction[:half] + fraction[half:2 * half]
    isotropic = 1.0 / half
    peak = int(np.argmax(folded))
    first = last = peak
    while last - first + 1 < half and folded[(first - 1) % half] > isotropic:
        first -= 1
    while last - first + 1 < half and folded[(last + 1) % half] > isotropic:
        last += 1
    start, end = first * width, (last + 1) * width
    if start < 0:
        start, end = start + 180.0, end + 180.0
    return start, end


def arc_text(start, end):
    """One arc with both ends in [0, 360): an arc through 0 reads e.g. 350–40°."""
    return f"{start % 360:.0f}–{end % 360:.0f}°"


def arcs_text(start, end):
    """The two centrally symmetric arcs of dominant_arc."""
    return f"{arc_text(start, end)} / {arc_text(start + 180, end + 180)}"


def continued_liquefaction(tables_folder):
    """What `make liquefaction-check` found (the cyclic stage continued until it liquefies), as
    text for the report; None if it was not run."""
    log = os.path.join(os.path.dirname(os.path.abspath(tables_folder)), "liquefaction-check",
                       "events.jsonl")
    if not os.path.exists(log):
        return None
    events = [json.loads(line) for line in open(log) if line.strip()]
    done = [e for e in events if e.get("status") == "ok" and e.get("stage") == "cyclic"]
    if not done:
        return None
    half_cycles = done[-1].get("summary", {}).get("half_cycles_to_initial_liquefaction", -1)
    limit = done[-1].get("summary", {}).get("cycles")
    if half_cycles is None or half_cycles < 0:
        return f"not within {limit} cycles either (`make liquefaction-check`)"
    return (f"continued (`make liquefaction-check`): initial liquefaction in half-cycle "
            f"{half_cycles}, i.e. cycle {(half_cycles + 1) // 2}")


def write_calibration(w, tables_folder, experiment, specimen):
    """The calibration section: the contact law and generation settings the run used (from its
    parameter stamps, runs/<exp>/params/), the experiment's calibration notes
    (experiments/<exp>.calibration.md), the rate check (rate-check/rate_check.md) and the rate
    ladders (rate-check/ladder-<start>-<sense>/ladder.md, the one after consolidation first) and
    the other stage kinds' rates (rate-check/stages/stage_rates.md)."""
    run_folder = os.path.dirname(os.path.abspath(tables_folder))
    stamp = os.path.join(run_folder, "params", "specimen.json")
    w("## Calibration (paper §2.3)")
    w("")
    if os.path.exists(stamp):
        with open(stamp) as f:
            params = json.load(f)
        m, g = params.get("material", {}), params.get("specimen", {})
        law = ", ".join(f"{k} = {m[k]:g}" for k in ("kn", "ks", "mu", "mu_r", "beta_n", "beta_s")
                        if k in m)
        w(f"Contact law used (SI; Table 1: kn = 3.3e4 N/m, ks = 1.65e4 N/m, μ = 0.36, μ_r = 0.25, "
          f"β = 0.45): {law or 'defaults'}.")
        w("")
        target = g.get("generation_target", "void_ratio")
        w(f"Specimen generation: generation_target = {target}, μ_gen = "
          f"{g.get('generation_mu', 0.0):g}, μ_r,gen = {g.get('generation_mu_r', 0.0):g}, "
          f"generation_pressure = {g.get('generation_pressure', 5e3):g} Pa → e before "
          f"consolidation {num(specimen['void_ratio'], '.4f') if specimen else '–'} "
          "(paper 0.743).")
        w("")
    notes = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "experiments",
                         f"{experiment}.calibration.md")
    if os.path.exists(notes):
        with open(notes) as f:
            w(f.read().rstrip())
        w("")
    w("### Loading rate")
    w("")
    w("The largest inertial number of every stage is in the checkpoint table above.")
    w("")
    rate = os.path.join(run_folder, "rate-check", "rate_check.md")
    if os.path.exists(rate):
        with open(rate) as f:
            w(f.read().rstrip())
    else:
        w(f"No rate check for this run (`make rate-check EXP={experiment}` writes one).")
    w("")
    def include(path, heading):
        """A side study's Markdown table under its heading, where the run has it."""
        if os.path.exists(path):
            w(heading)
            w("")
            with open(path) as f:
                w(f.read().rstrip())
            w("")
    include(os.path.join(run_folder, "diagnostics", "diagnostics.md"),
            f"### What the dashpots and the rate do (`make dashpot-diagnostics EXP={experiment}`)")
    for folder in tb.ladder_folders(run_folder):
        start, sense = tb.ladder_start_and_sense(folder)
        include(os.path.join(run_folder, folder, "ladder.md"),
                f"The rate ladder (`make rate-ladder EXP={experiment} LADDER_FROM={start} "
                f"LADDER_SENSE={sense}`, `{folder}/`):")
    include(os.path.join(run_folder, "rate-check", "stages", "stage_rates.md"),
            f"The consolidation's, the reconsolidation's and the branch shear's rates "
            f"(`make stage-rates EXP={experiment}`, `rate-check/stages/`):")


def density_range_row(path, e0):
    """The summary row of e0's relative density: in this law's terms (the mean e_max and e_min of
    make density-range) beside the paper's e0 in Toyoura sand's."""
    toyoura = density_range.relative_density(density_range.PAPER_E0, density_range.TOYOURA_E_MAX,
                                             density_range.TOYOURA_E_MIN)
    paper = (f"{100 * toyoura:.0f} % (e₀ {density_range.PAPER_E0} in Toyoura's e_max "
             f"{density_range.TOYOURA_E_MAX}, e_min {density_range.TOYOURA_E_MIN}, "
             "Verdugo & Ishihara 1996)")
    label = "relative density D_r of e₀ in this law's e_max / e_min (make density-range)"
    if not path or e0 is None:
        return (label, "– (no density range measured)", paper)
    with open(path, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return (label, "– (empty density range)", paper)
    e_max = sum(float(r["e_max"]) for r in rows) / len(rows)
    e_min = sum(float(r["e_min"]) for r in rows) / len(rows)
    dr = density_range.relative_density(e0, e_max, e_min)
    return (label, f"{100 * dr:.0f} % (e_max {e_max:.3f}, e_min {e_min:.3f}, {len(rows)} seeds)",
            paper)


def checkpoints_section(w, tables, expected, present, missing):
    """The table of checkpoints: each one's stage, steps, wall time, energy closure and hash."""
    w("## Checkpoints")
    w("")
    stage_rows = [(state, stage_record(tables, state)) for state in
                  expected + sorted(present - set(expected)) if state in present]
    limits = sorted({r["closure_warning"] for _, r in stage_rows
                     if r["closure_warning"] is not None})
    w("Each row is the stage that wrote the checkpoint: its steps, wall time and share of the "
      "whole study's stage time, the largest inertial number I sampled in it, and its energy "
      "balance closure: in J, ΔE_kin + ΔE_strain + heat − boundary work over its series, and "
      "relative, |that| / max(|work|, E_start) with E_start the kinetic and strain energy the "
      "specimen holds at the stage's first sample (flagged ⚠ above "
      "the stage's numerics.energy_closure_warning, "
      + (" / ".join(f"{x:g}" for x in limits) or "not recorded") + " here). At zero stress "
      "both work and E_start are tiny: the J column says how much energy the relative one "
      "stands for (docs/reliability.md, \"The energy closure of the published run\").")
    w("")
    w("| checkpoint | kind | stage | steps | wall (s) | share | max I | closure (J) | "
      "closure (relative) | state hash |")
    w("|---|---|---|---|---|---|---|---|---|---|")
    total_wall = sum(r["wall_s"] or 0.0 for _, r in stage_rows)
    flagged = []
    for state, r in stage_rows:
        closure = r["energy_closure"]
        mark = ""
        limit = r["closure_warning"]
        if closure is not None and limit is not None and abs(closure) > limit:
            mark = " ⚠"
            flagged.append(state)
        share = f"{100 * r['wall_s'] / total_wall:.1f} %" if r["wall_s"] and total_wall else "–"
        w(f"| `{state}.h5` | {r['kind']} | {r['stage']} | {r['steps'] or '–'} | "
          f"{num(r['wall_s'], '.1f')} | {share} | {num(r['max_inertial'], '.1e')} | "
          f"{num(r['closure_j'], '.1e')} | {num(closure, '.1e')}{mark} | "
          f"`{(tables.state_hash(state) or '?')[:16]}` |")
    w("")
    w(f"Stage time of the study: {total_wall:.0f} s summed over the stages (with make -j2, "
      "independent branches run side by side, so the wall time of the DAG is shorter).")
    if flagged:
        w("")
        w("**Energy balance warning**: the closure exceeds the threshold in " +
          ", ".join(f"`{f}.h5`" for f in flagged) + "; the time step or the rate may be too "
          "coarse there.")
    w("")
    if missing:
        w("**Missing checkpoints** (numbers that need them are shown as “–”): " +
          ", ".join(f"`{m}.h5`" for m in missing) + ".")
    else:
        w("All checkpoints of the study are present.")
    w("")


def specimen_summary(tables, density_range):
    """The summary's rows of the specimen and its consolidation; also the specimen's record."""
    # --- Specimen and consolidation ------------------------------------------------------
    summary_rows = []  # (quantity, this run, paper)
    grains = None
    for state in ("consolidated", "specimen", "a"):
        info = tables.inspect(state)
        if info and info.get("n_grains"):
            grains = info["n_grains"]
            break
    summary_rows.append(("grains", str(grains) if grains else "–", "not given (PFC3D)"))
    specimen = tables.inspect("specimen")
    summary_rows.append(("void ratio before consolidation",
                         num(specimen["void_ratio"], ".4f") if specimen else "–", "0.743"))
    summary_rows.append(density_range_row(density_range,
                                          specimen["void_ratio"] if specimen else None))
    consolidated = tables.lineage("consolidated")
    controller = (consolidated or {}).get("controller", {}) or {}
    recorded = controller.get("recorded_pressures") or \
        (event_summary(tables, "consolidated", "consolidate") or {}).get("recorded_pressures") or {}
    e50 = recorded.get("50000", {}).get("void_ratio")
    e100 = recorded.get("100000", {}).get("void_ratio")
    e_cons = controller.get("void_ratio")
    cc = (e50 - e100) / math.log10(2.0) if e50 is not None and e100 is not None else None
    summary_rows.append(("void ratio after consolidation (100 kPa, settled)", num(e_cons, ".4f"),
                         "not given"))
    summary_rows.append(("void ratio at p′ = 50 / 100 kPa (first reached)",
                         f"{num(e50, '.4f')} / {num(e100, '.4f')}", "not given"))
    summary_rows.append(("C_c = (e₅₀ − e₁₀₀)/log₁₀2", num(cc, ".4f"),
                         "“comparable to Toyoura sand” (≈ 0.01, range 0.005–0.03, physics.md §5)"))

    stiffness = []
    for direction, sign in (("pos", 1.0), ("neg", -1.0)):
        series = tables.series(f"mono_cons_{direction}")
        mask = series.last_segment(prefix="monotonic") if series is not None else None
        g = initial_shear_stiffness(series.rows(mask), sign) if mask is not None else None
        stiffness.append(num(g * 1e-6 if g is not None else None, ".1f"))
    summary_rows.append((f"secant shear stiffness over the first {STIFFNESS_STRAIN * 100:g} % of "
                         "constant-volume shear after consolidation, + / − (MPa)",
                         " / ".join(stiffness),
                         "k_s tuned to Toyoura's initial tangent stiffness for e₀ 0.732–0.752 "
                         "(no value given; small-strain G₀ ≈ 100 MPa at e 0.74, 100 kPa by "
                         "Iwasaki et al. 1978 [recall], secants at 0.1 % are several times "
                         "lower)"))
    return summary_rows, specimen


def cyclic_summary(tables, tables_folder, summary_rows):
    """Appends the cyclic stage's rows; returns p'0 and the paragraphs defining them."""
    # --- Cyclic shear --------------------------------------------------------------------
    p0 = tb.reference_pressure(tables)
    rows = tb.cyclic_rows(tables)
    cyclic_text = []
    if rows is not None and len(rows["p"]) > 2 and p0:
        amplitude = tb.shear_amplitude(rows) or float("nan")
        liq = liquefaction(rows, p0, engine_onset_step(tables))
        clock, reversals = liq["clock"], liq["reversals"]
        residual_a = tables.residual_strain("a")
        summary = event_summary(tables, "a", "cyclic") or {}
        cycles = summary.get("cycles", len(reversals) // 2)
        summary_rows.append(("p′₀ (Pa) / τ_amp (kPa) / CSR",
                             f"{p0:.0f} / {amplitude * KPA:.2f} / {amplitude / p0:.3f}",
                             "100 kPa / 25 kPa / 0.25"))
        summary_rows.append((f"cycles of cyclic shear (the stage's end: {end_words(summary)})",
                             str(cycles), "10 (the count of cycles)"))
        summary_rows.append(("residual strain at [a]", pct(residual_a), "−5.1 %"))
        if liq["initial"] is not None:
            k = liq["initial"]
            text = (f"{liq['initial_cycles']:.2f} cycles (sample at step {int(rows['step'][k])}, "
                    f"γ = {pct(rows['strain_zx'][k])})")
        else:
            text = f"not reached (min p′/p′₀ = {liq['min_p_ratio']:.3f})"
            continued = continued_liquefaction(tables_folder)
            if continued:
                text += "; " + continued
        summary_rows.append(("cycles to initial liquefaction, p′ < 0.05 p′₀", text,
                             "not given (Toyoura simple shear at CSR 0.25: N_L ≈ 1–5)"))
        if liq["double_amplitude"] is not None:
            k = liq["double_amplitude"]
            text = f"{clock[k]:.2f} cycles"
        else:
            text = f"not reached (max DA = {pct(liq['max_double_amplitude'], signed=False)})"
        summary_rows.append(("cycles to double-amplitude γ = 7.5 %", text, "not given"))
        stage_liq = summary.get("half_cycles_to_initial_liquefaction")
        cyclic_text.append(
            "Initial liquefaction is the first sample of the cyclic series with p′ < 0.05 p′₀ "
            "(p′₀ = the consolidation target), or, where the stage changed its rate there "
            "(cyclic.liquefied_strain_rate), the step of its own check, before the new rate's "
            "dashpot stress moves p′. Cycles are counted from the strain reversals: the stage "
            "samples at every reversal, reversal k is k/2 cycles, linear in step between; the "
            "cycles to initial liquefaction add to the last reversal before it half a cycle "
            "times the share of its half-cycle done, in steps against the previous "
            "half-cycle's, so that they depend on nothing after the onset. "
            "The double-amplitude strain at a sample is max γ − min γ over the current and the "
            "previous half-cycle. The stage's own check (every 10 steps, finer than the series) "
            f"recorded half_cycles_to_initial_liquefaction = {stage_liq} (−1: never).")

        ph = phases(rows, p0, amplitude, liq)
        Z, Zm = rows["coordination"], rows["mechanical_coordination"]
        zero, rec = ph["zero"], ph["recovery"]
        summary_rows.append(("P_s in the zero-stress phase", span(rows["P_s"][zero], 100, ".0f", " %"),
                             "45–60 %"))
        summary_rows.append(("P_r in the zero-stress phase", span(rows["P_r"][zero], 100, ".0f", " %"),
                             "80–100 %"))
        summary_rows.append(("P_s in the stress-recovery phase", span(rows["P_s"][rec], 100, ".0f", " %"),
                             "≈ 45 %"))
        summary_rows.append(("P_r in the stress-recovery phase", span(rows["P_r"][rec], 100, ".0f", " %"),
                             "75–80 %"))
        summary_rows.append(("Z = 2C/N in the zero-stress phase", span(Z[zero], 1, ".2f"),
                             "drops sharply below 2.8–2.9"))
        summary_rows.append(("Z = 2C/N in the stress-recovery phase", span(Z[rec], 1, ".2f"),
                             "back to 2.8–2.9"))
        summary_rows.append(("Z = 2C/N just before stress loss / just after recovery",
                             f"{span(Z[ph['entries']], 1, '.2f')} / {span(Z[ph['exits']], 1, '.2f')}",
                             "2.8–2.9 / 2.8–2.9"))
        got_back = ph["recovered"]
        summary_rows.append((
            f"after initial liquefaction, where \\|τ\\| ≥ {RECOVERED_RATIO} τ_amp again: "
            "Z = 2C/N / P_s / P_r",
            (f"{span(Z[got_back], 1, '.2f')} / {span(rows['P_s'][got_back], 100, '.0f', ' %')}"
             f" / {span(rows['P_r'][got_back], 100, '.0f', ' %')}"
             if got_back.any() else
             ("no sample: τ does not return to half its amplitude" if liq["initial"] is not None
              else "no initial liquefaction")),
            "2.8–2.9 / ≈ 45 % / 75–80 %"))
        last_range = last_zero_stress_range(rows["strain_zx"], zero)
        summary_rows.append((
            f"the last zero-stress range (\\|τ\\| < {ZERO_STRESS_RATIO} τ_amp after the onset), "
            "strain from / to",
            f"{pct(last_range[0])} to {pct(last_range[1])}" if last_range else "none",
            "about +3 % to −1 % (Fig. 5)"))
        n_rows = len(rows["tau"])
        before = np.arange(n_rows) < (liq["initial"] if liq["initial"] is not None else n_rows)
        for phase, mask in (("before initial liquefaction", before), ("in the zero-stress phase", zero),
                            ("in the stress-recovery phase", rec)):
            summary_rows.append((f"dashpots' share of \\|τ\\| / of p′ {phase}",
                                 share_text(dashpot_share(rows, mask)),
                                 "not given (PFC3D's rate not reported)"))
        summary_rows.append(("mechanical Z_m, zero-stress / recovery",
                             f"{span(Zm[zero], 1, '.2f')} / {span(Zm[rec], 1, '.2f')}",
                             "(paper's convention likely 2C/N)"))
        tol_zero = span(rows["P_s_tol"][zero], 100, ".0f", " %") if "P_s_tol" in rows else "–"
        tol_rec = span(rows["P_r_tol"][rec], 100, ".0f", " %") if "P_r_tol" in rows else "–"
        cyclic_text.append(
            f"Phases, over {ph['window']}: the **zero-stress phase** is every sample with "
            f"|τ| < {ZERO_STRESS_RATIO} τ_amp; the **stress-recovery phase** every sample with "
            f"|τ| ≥ {ZERO_STRESS_RATIO} τ_amp whose |τ| grows (τ·Δτ > 0, loading towards a "
            "reversal). “Before stress loss” is the sample just before each entry into the "
            "zero-stress phase, “after recovery” the first sample after each exit.")
        cyclic_text.append(
            "**P_s, P_r** (physics.md §4.5): over the active grain–grain contacts (F_nˡ > 0), P_s is "
            "the share whose trial shear force exceeded the slider limit μF_nˡ on the last step "
            "(slip flag), P_r the share whose trial rolling moment exceeded μ_r R̄ F_nˡ "
            "(rolling-slip flag). Tolerance variant |F_s| ≥ (1 − 10⁻⁶) μF_nˡ, "
            f"|M_r| ≥ (1 − 10⁻⁶) μ_r R̄ F_nˡ: P_s in the zero-stress phase {tol_zero}, P_r in "
            f"the recovery phase {tol_rec}. **Z** = 2C/N over all grains with C the active "
            "grain–grain contacts; Z_m = (2C − N₁)/(N − N₀ − N₁).")
        cyclic_text.append(
            "**The dashpots' share** of the stress in a phase is Σ|τ_v| / Σ|τ| and Σ|p_v| / Σp′ "
            "over its samples, where τ_v and p_v are the part of the Love stress that the normal "
            "and shear dashpot forces carry (series columns `tau_viscous`, `p_viscous`). A large "
            "share says the stress there depends on the loading rate (the rate check beside it).")
    else:
        cyclic_text.append("The cyclic stage (`a.h5`) is missing: no cyclic numbers.")
    return p0, cyclic_text


def anisotropy_summary(tables, present, branches, p0, summary_rows):
    """Appends the anisotropy rows of the summary; returns the baseline and the table's rows."""
    # --- Anisotropy after reconsolidation ------------------------------------------------
    aniso_rows = []
    points_A, points_axz = [], []
    cons = monotonic_anisotropy(tables, "cons", p0)
    for state in ["a"] + branches:
        gamma = tables.residual_strain(state) if state in present else None
        m = monotonic_anisotropy(tables, state, p0)
        fabric = tables.fabric(f"recon_{state}")
        histogram = tables.fabric_histogram(f"recon_{state}")
        recon = tables.lineage(f"recon_{state}")
        e_recon = ((recon or {}).get("controller") or {}).get("void_ratio")
        arc = dominant_arc(histogram) if histogram is not None else None
        a_xz = fabric.get("a_xz") if fabric else None
        points_A.append((gamma, m["A"]))
        points_axz.append((gamma, a_xz))
        paper_gamma = PAPER_RESIDUAL_PERCENT.get(state)
        aniso_rows.append((
            f"[{state}]", pct(gamma), f"{paper_gamma:+.1f} %" if paper_gamma is not None else "–",
            num(e_recon, ".4f"),
            num(m["tau_pos"] * KPA if m["tau_pos"] is not None else None, ".1f"),
            num(m["tau_neg"] * KPA if m["tau_neg"] is not None else None, ".1f") + m["strain_note"],
            num(m["A"], "+.3f"), num(a_xz, "+.3f"), num(fabric.get("a") if fabric else None),
            num(fabric["fourier"]["a2"] if fabric else None),
            num(fabric["fourier"].get("theta_a_paper_deg") if fabric else None, ".0f"),
            arc_text(*arc) if arc else "–",
            PAPER_ANISOTROPY.get(state, "–")))
    crossings_A = sign_changes(points_A)
    crossings_axz = sign_changes(points_axz)
    summary_rows.append(("residual strain where the monotonic anisotropy A changes sign",
                         ", ".join(pct(c) for c in crossings_A) or "– (no sign change)",
                         "≈ −2 % ([c]); not the midpoint −1.15 %"))
    # The paper names no strain of the monotonic shear at which it reads the anisotropy: the
    # sign change with A read at 1, 2 and 3 % says how much the choice moves it.
    by_strain = []
    for strain in A_SIGN_CHANGE_STRAINS:
        points = [(tables.residual_strain(state) if state in present else None,
                   monotonic_anisotropy(tables, state, p0, strain, at_end=False)["A"])
                  for state in ["a"] + branches]
        found = sign_changes(points)
        by_strain.append(f"{strain * 100:.0f} %: " + (", ".join(pct(c) for c in found) or "none"))
    summary_rows.append(("the same with A read at ±1, ±2 and ±3 % of the monotonic shears",
                         "; ".join(by_strain), "≈ −2 % ([c]); the paper reads A at no stated strain"))
    if "a" in present and "e" in present:
        midpoint = 0.5 * (tables.residual_strain("a") + tables.residual_strain("e"))
        summary_rows.append(("the midpoint of [a]'s and [e]'s residual strains",
                             pct(midpoint), "−1.15 % (of −5.1 and +2.8 %), where the paper's "
                             "anisotropy does not vanish"))
    summary_rows.append(("residual strain where the fabric a_xz changes sign",
                         ", ".join(pct(c) for c in crossings_axz) or "– (no sign change)",
                         "≈ −2 % ([c] nearly isotropic)"))
    for state, paper_arc in (("a", "90–160° / 270–340°"), ("e", "10–100° / 190–280°")):
        histogram = tables.fabric_histogram(f"recon_{state}")
        fabric = tables.fabric(f"recon_{state}")
        if histogram is not None and fabric is not None:
            start, end = dominant_arc(histogram)
            text = (f"{arcs_text(start, end)} "
                    f"(Fourier θ_a = {fabric['fourier']['theta_a_paper_deg']:.0f}°)")
        else:
            text = f"– (recon_{state}.h5 missing)"
        summary_rows.append((f"[{state}] rose peaks, paper angles", text, paper_arc))
    return cons, aniso_rows


def anisotropy_section(w, tables, residual_states, cons, aniso_rows):
    w("## Anisotropy after reconsolidation")
    w("")
    w(f"τ₊ is τ at γ = +{ANISOTROPY_STRAIN * 100:.0f} % of the positive monotonic shear, τ₋ at "
      f"γ = −{ANISOTROPY_STRAIN * 100:.0f} % of the negative one (strain of the monotonic stage); "
      "**A = (τ₊ + τ₋)/p′₀**: < 0 when the negative direction is the stronger (the paper's [a]), "
      "> 0 when the positive is. a_xz is the fabric deviator component (15/2)F′_xz of recon_X "
      "(our angle θ: a_xz > 0 puts normals near 45°/225°, the paper's 135°/315°); a = √(3/2 a:a); "
      "a₂ and θ_a the 2D Fourier fit in the xz-plane (θ_a in paper angles); the arc is the run "
      "of 10° bins around the peak holding more than the isotropic share (paper angles).")
    w("")
    if cons["A"] is not None:
        w(f"Baseline after the first consolidation (mono_cons): τ₊ = {cons['tau_pos'] * KPA:.1f} kPa, "
          f"τ₋ = {cons['tau_neg'] * KPA:.1f} kPa, A = {cons['A']:+.3f} (inherent anisotropy of "
          "the specimen).")
        w("")
    w("| state | γ_res | paper γ_res | e after recon | τ₊ (kPa) | τ₋ (kPa) | A | a_xz | a | a₂ | "
      "θ_a paper (°) | peak arc (paper) | paper says |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in aniso_rows:
        w("| " + " | ".join(row) + " |")
    w("")
    # Paths (not sign) of the states: branches reached by loading rather than unloading.
    if residual_states:
        ordered = [(s, tables.residual_strain(s)) for s in residual_states]
        w("Order in which the residual states were reached: " +
          " → ".join(f"[{s}] {pct(g)}" for s, g in ordered) + ".")
        w("")


def findings_section(w, experiment, versions):
    """The experiment's hand-scored findings, where they score this engine's run."""
    findings = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "experiments",
                            f"{experiment}.findings.md")
    if os.path.exists(findings):
        with open(findings) as f:
            text = f.read().rstrip()
        scored = findings_engine(text)
        w("## The paper's findings, one by one")
        w("")
        if scored is None or scored in versions:
            w(text)
        else:
            # Hand-scored numbers of another engine's run would read as this run's.
            w(f"`experiments/{experiment}.findings.md` scores the run of engine `{scored}`, not "
              "this one (" + ", ".join(f"`{v}`" for v in versions) + "): it is not repeated "
              "here. The tables above are this run's.")
        w("")


def figures_section(w, figures, out):
    """Every figure of the index, with the checkpoints and hashes it was drawn from."""
    w("## Figures")
    w("")
    index_path = os.path.join(figures, "index.json")
    index = json.load(open(index_path)) if os.path.exists(index_path) else {"figures": [], "skipped": []}
    relative = os.path.relpath(figures, os.path.dirname(os.path.abspath(out)) or ".")
    for figure in index.get("figures", []):
        png = next((f for f in figure["files"] if f.endswith(".png")), None)
        if png:
            w(f"### {figure['title']}")
            w("")
            w(f"![{figure['name']}]({relative}/{png})")
            w("")
            w("Sources: " + ", ".join(f"`{s}.h5` `{(h or '?')[:16]}`"
                                      for s, h in figure["sources"].items()))
            w("")
    for skipped in index.get("skipped", []):
        w(f"- {skipped['figure']} not drawn: {skipped['reason']}")
    if not os.path.exists(index_path):
        w(f"- no figures: {index_path} not found (run figures.py first)")
    w("")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tables", required=True)
    parser.add_argument("--figures", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--experiment")
    parser.add_argument("--density-range",
                        help="density-range.csv of the experiment (make density-range): the "
                        "relative density of e0 in this law's terms in the summary")
    parser.add_argument("--ensemble",
                        help="a make ensemble output folder (seeds.csv, summary.csv) that holds "
                        "this run's seed: the report then says where the seed sits in it")
    parser.add_argument("--seed", type=int,
                        help="this run's seed in --ensemble (default: the experiment's name, "
                        "<exp>-seed<n>)")
    args = parser.parse_args()
    if not os.path.isdir(args.tables):
        print(f"report.py: error: no table folder {args.tables}", file=sys.stderr)
        return 1
    tables = tb.Tables(args.tables)
    experiment = args.experiment or tables.experiment() or "unknown"
    lines = []
    w = lines.append

    present = set(tables.states())
    residual_states = tables.residual_states()
    branches = [s for s in residual_states if s != "a"] or PAPER_BRANCHES
    # The checkpoints of the study's DAG; the branch names come from the run.
    expected = dag_checkpoints.checkpoints(branches)
    missing = [s for s in expected if s not in present]

    w(f"# Report: experiment `{experiment}`")
    w("")
    w("Generated by `analysis/report.py` from the tables that `dem-series`, `dem-fabric` and "
      "`dem-inspect` wrote from the checkpoints (`tables/`), beside the values the paper reports "
      "in its text. Conventions (physics.md §0): SI inside, stresses in kPa here, "
      "compression-positive; τ = τ_zx (> 0 resisting positive shear); γ = engineering γ_zx; "
      "“positive direction” = increasing γ = the unloading direction at the end of cyclic shear.")
    w("")
    versions = engine_versions(tables)
    if versions:
        w("Engine version (`git describe` of the build, from the provenance events): "
          + ", ".join(f"`{v}`" for v in versions) + ". Another engine gives other state hashes.")
        w("")
    checkpoints_section(w, tables, expected, present, missing)
    summary_rows, specimen = specimen_summary(tables, args.density_range)
    p0, cyclic_text = cyclic_summary(tables, args.tables, summary_rows)
    cons, aniso_rows = anisotropy_summary(tables, present, branches, p0, summary_rows)

    # --- Write ---------------------------------------------------------------------------
    w("## Summary beside the paper")
    w("")
    w("| quantity | this run | paper |")
    w("|---|---|---|")
    for quantity, ours, paper in summary_rows:
        w(f"| {quantity} | {ours} | {paper} |")
    w("")
    if args.ensemble:
        seed = args.seed if args.seed is not None else seed_in_ensemble.seed_of_experiment(
            experiment)
        if seed is None:
            print(f"report.py: error: --ensemble needs --seed: the experiment '{experiment}' "
                  "is not named <exp>-seed<n>", file=sys.stderr)
            return 1
        try:
            lines += seed_in_ensemble.section(args.ensemble, seed, versions)
        except seed_in_ensemble.SeedInEnsembleError as e:
            print(f"report.py: error: {e}", file=sys.stderr)
            return 1
    write_calibration(w, args.tables, experiment, specimen)
    w("## Cyclic shear: definitions")
    w("")
    for paragraph in cyclic_text:
        w(paragraph)
        w("")
    anisotropy_section(w, tables, residual_states, cons, aniso_rows)
    findings_section(w, experiment, versions)
    figures_section(w, args.figures, args.out)
    text = "\n".join(lines)
    temporary = args.out + ".tmp"
    with open(temporary, "w") as f:
        f.write(text)
    os.replace(temporary, args.out)
    print(f"report.py: wrote {args.out}" + (f" ({len(missing)} checkpoints missing)" if missing else ""),
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
