#!/usr/bin/python3
"""Figures 3-9 of the paper from the tables of one experiment.

    figures.py --tables runs/<exp>/tables --out runs/<exp>/figures [--experiment NAME]

Reads only what dem-series, dem-fabric and dem-inspect wrote (see tables.py); writes
figN_<what>.png and .pdf per figure, plus index.json (what was drawn, from which checkpoints,
what was missing). A figure whose inputs are missing is skipped with a note, not an error.
Every figure carries the experiment name and the state hashes of its source checkpoints in its
metadata (PNG text chunks; PDF Subject/Keywords).

Conventions (physics.md section 0): stresses compression-positive, tau = tau_zx (> 0 resisting
positive shear), gamma = engineering gamma_zx; the rose diagrams use the paper's angle
theta_paper = 180 - theta with theta = atan2(n_z, n_x).
"""

import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import tables as tb  # noqa: E402

KPA = 1e-3
PERCENT = 100.0
STATE_COLOURS = ["black", "tab:red", "tab:green", "tab:blue", "tab:purple", "tab:orange",
                 "tab:brown", "tab:cyan"]
ANGLE_NOTE = ("angle: paper convention θ_paper = 180° − θ, θ = atan2(n_z, n_x); "
              "σ₁ of positive shear at 45°/225°")


class FigureWriter:
    def __init__(self, tables, out, experiment):
        self.tables = tables
        self.out = out
        self.experiment = experiment
        self.index = {"experiment": experiment, "figures": [], "skipped": []}

    def skip(self, figure, reason):
        print(f"figures.py: {figure} skipped: {reason}", file=sys.stderr)
        self.index["skipped"].append({"figure": figure, "reason": reason})

    def save(self, fig, name, title, sources):
        hashes = {state: self.tables.state_hash(state) for state in sources}
        described = "; ".join(f"{s}.h5 {h}" for s, h in hashes.items())
        png_meta = {"Title": title, "Experiment": self.experiment,
                    "Source": described, "Software": "analysis/figures.py"}
        pdf_meta = {"Title": title, "Subject": f"experiment {self.experiment}; {described}",
                    "Keywords": f"experiment={self.experiment} " +
                                " ".join(f"{s}={h}" for s, h in hashes.items()),
                    "Creator": "analysis/figures.py", "CreationDate": None}
        paths = []
        for ext, meta in (("png", png_meta), ("pdf", pdf_meta)):
            path = os.path.join(self.out, f"{name}.{ext}")
            fig.savefig(path, dpi=150, metadata=meta)
            paths.append(path)
        plt.close(fig)
        self.index["figures"].append({"name": name, "title": title, "files": [os.path.basename(p) for p in paths],
                                      "sources": hashes})
        print(f"figures.py: wrote {paths[0]} (+pdf)", file=sys.stderr)

    def write_index(self):
        with open(os.path.join(self.out, "index.json"), "w") as f:
            json.dump(self.index, f, indent=2)
            f.write("\n")


def state_label(tables, state):
    strain = tables.residual_strain(state)
    suffix = f" (γ_res = {strain * PERCENT:+.2f} %)" if strain is not None else ""
    return f"[{state}]{suffix}"


def finish(fig, writer, bottom=0.035, top=1.0):
    """Layout, plus the experiment's name in the bottom-right corner, clear of the data."""
    fig.tight_layout(rect=(0, bottom, 1, top))
    fig.text(0.995, 0.005, f"experiment: {writer.experiment}", ha="right", va="bottom",
             fontsize=7, color="0.4")


def cyclic_or_skip(writer, figure):
    rows = tb.cyclic_rows(writer.tables)
    if rows is None or len(rows["p"]) < 2:
        writer.skip(figure, "a.h5 (end of cyclic shear) or its cyclic series is missing")
        return None
    return rows


def fig3_stress_path(writer):
    rows = cyclic_or_skip(writer, "fig3")
    if rows is None:
        return
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(rows["p"] * KPA, rows["tau"] * KPA, color="black", lw=0.9, label="cyclic shear")
    ax.plot(rows["p"][0] * KPA, rows["tau"][0] * KPA, "o", color="tab:blue", label="start")
    ax.plot(rows["p"][-1] * KPA, rows["tau"][-1] * KPA, "s", color="tab:red", label="end [a]")
    amplitude = tb.shear_amplitude(rows)
    if amplitude:
        for sign in (1, -1):
            ax.axhline(sign * amplitude * KPA, color="0.6", ls=":", lw=0.8)
        ax.text(0.01, amplitude * KPA, " ±τ_amp", color="0.4", fontsize=8, va="bottom",
                transform=ax.get_yaxis_transform())
    ax.set_xlabel("mean effective stress p′ (kPa)")
    ax.set_ylabel("shear stress τ_zx (kPa)")
    ax.set_xlim(left=0)
    ax.set_title("Fig. 3  Effective stress path, constant-volume cyclic shear")
    # Below the axes: inside, "best" placed it over the ±τ_amp label.
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8)
    ax.grid(alpha=0.3)
    finish(fig, writer)
    writer.save(fig, "fig3_stress_path", "Fig. 3  Effective stress path during constant-volume cyclic shear",
                ["a"])


def fig4_stress_strain(writer):
    rows = cyclic_or_skip(writer, "fig4")
    if rows is None:
        return
    tables = writer.tables
    states = tables.residual_states()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(rows["strain_zx"] * PERCENT, rows["tau"] * KPA, color="black", lw=0.9,
            label="cyclic shear")
    # The continuation from [a] through the branch points, from the longest branch lineage.
    branches = [s for s in states if s != "a"]
    if branches:
        series = tables.series(branches[-1])
        cyclic_index = series.segments()
        cyclic_at = max(i for i, name in cyclic_index if name == "cyclic") if any(
            name == "cyclic" for _, name in cyclic_index) else -1
        mask = series.segment > cyclic_at
        ax.plot(series["strain_zx"][mask] * PERCENT, series["tau"][mask] * KPA, color="tab:gray",
                lw=0.9, ls="--", label="continued shear to [b]–[e]")
    for k, state in enumerate(states):
        series = tables.series(state)
        gamma, tau = series["strain_zx"][-1], series["tau"][-1]
        ax.plot(gamma * PERCENT, tau * KPA, "o", color=STATE_COLOURS[k % len(STATE_COLOURS)],
                ms=6, zorder=5)
        # Alternately above and below: neighbouring states often sit close together.
        ax.annotate(f"[{state}] {gamma * PERCENT:+.2f} %", (gamma * PERCENT, tau * KPA),
                    textcoords="offset points", xytext=(4, 7) if k % 2 == 0 else (4, -14),
                    fontsize=8, color=STATE_COLOURS[k % len(STATE_COLOURS)])
    # Room for the labels of the states at the ends of the data.
    ax.margins(x=0.1, y=0.12)
    ax.set_xlabel("shear strain γ_zx (%)")
    ax.set_ylabel("shear stress τ_zx (kPa)")
    ax.set_title("Fig. 4  Stress–strain, constant-volume cyclic shear;\nresidual strains [a]–[e]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    finish(fig, writer)
    writer.save(fig, "fig4_stress_strain", "Fig. 4  Stress-strain relationship during constant-volume "
                "cyclic shear with the residual-strain states", ["a"] + branches)


def fig5_sliding_rolling(writer):
    rows = cyclic_or_skip(writer, "fig5")
    if rows is None:
        return
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    gamma = rows["strain_zx"] * PERCENT
    ax.plot(gamma, rows["P_s"] * PERCENT, color="black", lw=0.9, label="P_s sliding (slip flag)")
    ax.plot(gamma, rows["P_r"] * PERCENT, color="tab:red", lw=0.9,
            label="P_r rolling (rolling-slip flag)")
    if "P_s_tol" in rows:
        ax.plot(gamma, rows["P_s_tol"] * PERCENT, color="black", lw=0.6, ls=":",
                label="P_s, |F_s| ≥ (1−10⁻⁶) μF_n")
        ax.plot(gamma, rows["P_r_tol"] * PERCENT, color="tab:red", lw=0.6, ls=":",
                label="P_r, |M_r| ≥ (1−10⁻⁶) μ_r R̄ F_n")
    ax.set_xlabel("shear strain γ_zx (%)")
    ax.set_ylabel("proportion of grain–grain contacts (%)")
    ax.set_ylim(0, 105)
    ax.set_title("Fig. 5  Sliding P_s and rotating P_r contacts, cyclic shear")
    ax.legend(loc="best", fontsize=7)
    ax.grid(alpha=0.3)
    finish(fig, writer)
    writer.save(fig, "fig5_sliding_rolling", "Fig. 5  Proportion of sliding (P_s) and rotating (P_r) "
                "contacts during constant-volume cyclic shear", ["a"])


def fig6_coordination(writer):
    rows = cyclic_or_skip(writer, "fig6")
    if rows is None:
        return
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    gamma = rows["strain_zx"] * PERCENT
    ax.plot(gamma, rows["coordination"], color="black", lw=0.9, label="Z = 2C/N (grain–grain)")
    ax.plot(gamma, rows["mechanical_coordination"], color="tab:blue", lw=0.9,
            label="Z_m = (2C − N₁)/(N − N₀ − N₁)")
    ax.axhspan(2.8, 2.9, color="tab:orange", alpha=0.2, label="paper: 2.8–2.9")
    ax.set_xlabel("shear strain γ_zx (%)")
    ax.set_ylabel("coordination number (–)")
    ax.set_title("Fig. 6  Coordination number, constant-volume cyclic shear")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    finish(fig, writer)
    writer.save(fig, "fig6_coordination", "Fig. 6  Coordination number during constant-volume cyclic shear",
                ["a"])


def monotonic_rows(tables, state):
    """Rows of the monotonic stage of mono_<state>.h5 (its last segment), or None."""
    series = tables.series(f"mono_{state}")
    if series is None:
        return None
    mask = series.last_segment(prefix="monotonic")
    return series.rows(mask) if mask is not None else None


def monotonic_figure(writer, figure, name, title, groups):
    """Stress path and stress-strain of monotonic shear. groups: (label, colour, base) with
    mono_<base>_pos / _neg as the checkpoints."""
    fig, (path_ax, curve_ax) = plt.subplots(1, 2, figsize=(11, 4.5))
    sources, missing = [], []
    for label, colour, base in groups:
        for direction, style in (("pos", "-"), ("neg", "--")):
            rows = monotonic_rows(writer.tables, f"{base}_{direction}")
            if rows is None:
                missing.append(f"mono_{base}_{direction}.h5")
                continue
            sources.append(f"mono_{base}_{direction}")
            text = f"{label} {'positive' if direction == 'pos' else 'negative'}"
            path_ax.plot(rows["p"] * KPA, rows["tau"] * KPA, color=colour, ls=style, lw=1,
                         label=text)
            curve_ax.plot(rows["strain_zx"] * PERCENT, rows["tau"] * KPA, color=colour, ls=style,
                          lw=1, label=text)
    if not sources:
        plt.close(fig)
        writer.skip(figure, "missing " + ", ".join(missing))
        return
    path_ax.set_xlabel("mean effective stress p′ (kPa)")
    path_ax.set_ylabel("shear stress τ_zx (kPa)")
    path_ax.set_xlim(left=0)
    curve_ax.set_xlabel("shear strain γ_zx of the monotonic stage (%)")
    curve_ax.set_ylabel("shear stress τ_zx (kPa)")
    for ax in (path_ax, curve_ax):
        ax.grid(alpha=0.3)
        ax.axhline(0, color="0.5", lw=0.5)
    curve_ax.axvline(0, color="0.5", lw=0.5)
    curve_ax.legend(fontsize=7, loc="best")
    fig.suptitle(title + ("" if not missing else f"   (missing: {', '.join(missing)})"),
                 fontsize=10)
    finish(fig, writer)
    writer.save(fig, name, title, sources)


def fig7_monotonic_a(writer):
    tables = writer.tables
    monotonic_figure(writer, "fig7", "fig7_monotonic_a",
                     "Fig. 7  Constant-volume monotonic shear after reconsolidation at [a] "
                     "and after consolidation",
                     [(state_label(tables, "a"), "tab:red", "a"),
                      ("consolidation", "black", "cons")])


def fig8_monotonic_states(writer):
    tables = writer.tables
    states = tables.residual_states() or ["a"]
    groups = [(state_label(tables, s), STATE_COLOURS[k % len(STATE_COLOURS)], s)
              for k, s in enumerate(states)]
    monotonic_figure(writer, "fig8", "fig8_monotonic_states",
                     "Fig. 8  Constant-volume monotonic shear after reconsolidation from "
                     "[a]–[e]", groups)


def fig9_roses(writer):
    tables = writer.tables
    states = tables.residual_states()
    # The paper shows [a], [c], [e]: the first, the middle and the last residual state.
    wanted = [s for s in ("a", "c", "e") if s in states] if set(("a", "c", "e")) & set(states) \
        else states[:: max(1, len(states) // 3)]
    available = [s for s in wanted if tables.has(f"recon_{s}", "fabric.csv")]
    missing = [f"recon_{s}.h5" for s in ("a", "c", "e") if s not in available]
    if not available:
        writer.skip("fig9", "missing " + ", ".join(missing))
        return
    fig, axes = plt.subplots(1, len(available), subplot_kw={"projection": "polar"},
                             figsize=(4.2 * len(available), 4.8), squeeze=False)
    peak = max(tables.fabric_histogram(f"recon_{s}")["fraction_paper_angle"].max()
               for s in available) * PERCENT
    for ax, state in zip(axes[0], available):
        histogram = tables.fabric_histogram(f"recon_{state}")
        lo = np.radians(histogram["bin_deg_lo"])
        width = np.radians(histogram["bin_deg_hi"] - histogram["bin_deg_lo"])
        fraction = histogram["fraction_paper_angle"] * PERCENT
        ax.bar(lo, fraction, width=width, align="edge", color="tab:blue", edgecolor="black",
               linewidth=0.4)
        # Isotropic reference: every bin holds 1/bins.
        ax.plot(np.linspace(0, 2 * np.pi, 361), np.full(361, 100.0 / len(fraction)),
                color="tab:red", lw=0.8, ls="--")
        ax.set_ylim(0, peak * 1.1)
        ax.set_rlabel_position(112.5)
        ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
        ax.set_theta_zero_location("E")
        ax.set_theta_direction(1)
        ax.set_thetagrids(range(0, 360, 30))
        ax.tick_params(labelsize=7)
        info = tables.fabric(f"recon_{state}") or {}
        fourier = info.get("fourier", {})
        details = []
        if "a_xz" in info:
            details.append(f"a_xz = {info['a_xz']:+.3f}, a = {info['a']:.3f}")
        if "theta_a_paper_deg" in fourier:
            details.append(f"a₂ = {fourier['a2']:.3f}, θ_a,paper = {fourier['theta_a_paper_deg']:.0f}°")
        if "N_c" in info:
            details.append(f"N_c = {info['N_c']}")
        ax.set_title(f"recon {state_label(tables, state)}\n" + "\n".join(details), fontsize=8,
                     pad=14)
    fig.suptitle("Fig. 9  Contact-normal orientation in the xz-plane after reconsolidation "
                 "(fraction per 10° bin, %; dashed: isotropic)", fontsize=10)
    fig.text(0.5, 0.03, ANGLE_NOTE, ha="center", fontsize=8, color="0.2")
    fig.text(0.5, 0.005, "a_xz = (15/2)F′_xz > 0: normals gather near θ_paper = 135°/315°; "
             "a₂, θ_a: 2D Fourier fit (θ_a in paper angles)", ha="center", fontsize=7,
             color="0.3")
    finish(fig, writer, bottom=0.07, top=0.93)
    writer.save(fig, "fig9_fabric_roses", "Fig. 9  Circular histograms of contact normal orientation "
                "(xz-plane) after reconsolidation; " + ANGLE_NOTE,
                [f"recon_{s}" for s in available])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tables", required=True, help="folder of the tools' CSV/JSON tables")
    parser.add_argument("--out", required=True, help="folder for the PNG/PDF figures")
    parser.add_argument("--experiment", help="experiment name (default: from the tables)")
    args = parser.parse_args()
    if not os.path.isdir(args.tables):
        print(f"figures.py: error: no table folder {args.tables}", file=sys.stderr)
        return 1
    os.makedirs(args.out, exist_ok=True)
    tables = tb.Tables(args.tables)
    experiment = args.experiment or tables.experiment() or "unknown"
    writer = FigureWriter(tables, args.out, experiment)
    for draw in (fig3_stress_path, fig4_stress_strain, fig5_sliding_rolling, fig6_coordination,
                 fig7_monotonic_a, fig8_monotonic_states, fig9_roses):
        draw(writer)
    writer.write_index()
    return 0


if __name__ == "__main__":
    sys.exit(main())
