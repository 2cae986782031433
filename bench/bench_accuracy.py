#!/usr/bin/env python3
"""Run time against error: the numerical settings of the shear stages measured against the
most conservative setting (`make bench-accuracy`, issue 5).

One consolidated specimen of the experiment is built once (dem-specimen, dem-consolidate with
the experiment file as it is). From it, for every setting of the grid, two tests run:
  mono    constant-volume monotonic shear (dem-shear --monotonic +) to --strain (5 %),
  cyclic  cyclic constant-volume shear (dem-cyclic) at the experiment's CSR up to initial
          liquefaction (p' < 0.05 p'0, cyclic.stop_at_liquefaction), at most --max-cycles.
The grid varies one knob at a time around the experiment's defaults -- numerics.dt_factor, the
shear rate (monotonic/cyclic.strain_rate, 1/s), numerics.density_scaling,
numerics.skin_fraction -- adds the inertial rate mode (rate_mode "inertial") at a few target
inertial numbers, and the reference: smallest dt factor, slowest rate, no density scaling.

Error of a test (dimensionless): RMS of tau - tau_ref and of p' - p'_ref on a common grid,
each normalised by the reference's peak |tau|; the test's error is the larger of the two.
Monotonic curves are compared on a gamma grid from 0 to --strain. Cyclic ones are compared
against the loading cycle N (gamma is not monotonic there): N = k/2 at the k-th reversal,
in between in proportion to the strain path sum |d gamma|, up to the last reversal that both
runs reached. The liquefying half-cycle itself is left out of that RMS: its flow is chaotic
(a different time step alone changes it completely); it is measured by the cycles to
liquefaction N_liq = half-cycles completed before initial liquefaction / 2 (cycles, 0.5
resolution), dN = N_liq - N_liq,ref, and the strain path to liquefaction.
A setting's error is the larger of its two tests'; its wall time (s) the sum of the stages'
own wall_s (events log). A replica of the reference with a 5 % longer time step, a change
that should not matter, measures the chaos floor of each test (its error and |dN|). Chosen
defaults: the fastest setting whose monotonic and cyclic errors are each <= max(--tolerance,
that test's floor) and whose |dN| <= max(--max-dcycles, the replica's).

Outputs in --out: accuracy.csv (one row per setting), accuracy.png (wall time against error,
Pareto front marked, inertial-mode runs with another marker), accuracy.json (the choice).
Each run lives in its own folder under --out/runs/ and is skipped when its result is there,
so the script resumes after an interruption, and a per-run lock lets several invocations
(or --jobs > 1) share the folder safely. Folder names carry a digest of the experiment file,
the test options and the stage binaries, so a rebuilt binary starts a fresh study. A stage
that fails (a stability-guard trip) is a result: its setting gets an infinite error. Every
run samples every --sample-strain of shear strain, so all curves have the same resolution;
with the inertial mode the samples are also where the rate is updated. --plan prints the runs
with their estimated steps and wall times without running them.
"""
import argparse
import concurrent.futures
import contextlib
import csv
import fcntl
import hashlib
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

# Knob values of each grid (the defaults come from the experiment file). Rates in 1/s.
GRIDS = {
    "full": {
        "dt_factor": [0.2, 0.4, 0.6, 0.8, 0.95],
        "rate": [1.0, 2.0, 5.0, 10.0, 20.0, 30.0],
        "density_scaling": [1.0, 10.0, 100.0],
        "skin_fraction": [0.02, 0.05, 0.1, 0.2, 0.3],
        "inertial_targets": [3e-5, 1e-4, 3e-4, 1e-3],
        "inertial_cap": 100.0,
    },
    # End-to-end check of the machinery in a minute or two (with experiments/tiny.json and a
    # short --strain); its numbers mean nothing.
    "smoke": {
        "dt_factor": [0.4, 0.8],
        "rate": [10.0, 20.0, 40.0],
        "density_scaling": [1.0, 10.0],
        "skin_fraction": [0.05, 0.1],
        "inertial_targets": [5e-4],
        "inertial_cap": 100.0,
    },
}


def log(*parts):
    print("bench-accuracy:", *parts, file=sys.stderr, flush=True)


def fmt(value):
    return ("%g" % value).replace("+", "")


def write_atomic(path, text):
    tmp = "%s.tmp.%d" % (path, os.getpid())
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def digest(value):
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:10]


def file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@contextlib.contextmanager
def locked(path, wait=True):
    """Exclusive lock on path (a side file): one process runs a given job at a time. Yields
    whether the lock is held; with wait=False it is not when another process holds it."""
    with open(path, "a+", encoding="utf-8") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


# ----------------------------------------------------------------------------- settings


class Setting:
    """One point of the grid: the numerics and rate keys of both tests."""

    def __init__(self, dt_factor, rate, density_scaling, skin_fraction, target=None, cap=None,
                 role="fixed", varied=""):
        self.dt_factor = dt_factor
        self.rate = rate  # fixed rate, or the cap of the inertial mode (1/s)
        self.density_scaling = density_scaling
        self.skin_fraction = skin_fraction
        self.target = target  # inertial number of the inertial mode, None for fixed
        self.role = role  # reference | default | fixed | inertial
        self.varied = varied  # which knob differs from the defaults
        if target is not None:
            self.rate = cap

    @property
    def inertial(self):
        return self.target is not None

    @property
    def name(self):
        rate = ("I%s-cap%s" % (fmt(self.target), fmt(self.rate)) if self.inertial
                else "r%s" % fmt(self.rate))
        return "dt%s_%s_ds%s_sk%s" % (fmt(self.dt_factor), rate, fmt(self.density_scaling),
                                      fmt(self.skin_fraction))

    def key(self):
        return (self.dt_factor, self.rate, self.density_scaling, self.skin_fraction, self.target)


def build_grid(grid, defaults):
    """Reference, defaults, one knob at a time, inertial mode at each target."""
    dt0, rate0, ds0, skin0 = (defaults["dt_factor"], defaults["rate"],
                              defaults["density_scaling"], defaults["skin_fraction"])
    settings = [Setting(min(grid["dt_factor"]), min(grid["rate"]), 1.0, skin0, role="reference"),
                # The reference again with a 5 % longer step, a change that should not matter:
                # its difference from the reference is the floor below which an error is chaos.
                Setting(1.05 * min(grid["dt_factor"]), min(grid["rate"]), 1.0, skin0,
                        role="replica"),
                Setting(dt0, rate0, ds0, skin0, role="default")]
    for dt in grid["dt_factor"]:
        settings.append(Setting(dt, rate0, ds0, skin0, varied="dt_factor"))
    for rate in grid["rate"]:
        settings.append(Setting(dt0, rate, ds0, skin0, varied="rate"))
    for ds in grid["density_scaling"]:
        settings.append(Setting(dt0, rate0, ds, skin0, varied="density_scaling"))
    for skin in grid["skin_fraction"]:
        settings.append(Setting(dt0, rate0, ds0, skin, varied="skin_fraction"))
    for target in grid["inertial_targets"]:
        settings.append(Setting(dt0, None, ds0, skin0, target=target, cap=grid["inertial_cap"],
                                role="inertial", varied="target_inertial_number"))
    unique, seen = [], {}
    for s in settings:  # the first role wins: reference, then default
        if s.key() not in seen:
            seen[s.key()] = s
            unique.append(s)
    return unique


# ----------------------------------------------------------------------------- running


class Bench:
    def __init__(self, args):
        self.args = args
        self.bin = args.bin
        self.out = os.path.abspath(args.out)
        with open(args.exp, encoding="utf-8") as f:
            self.raw_config = json.load(f)
        # Every default as the stages apply it: the schema's own, never restated here.
        resolved = subprocess.run([self.tool("dem-config"), "--resolve", args.exp],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if resolved.returncode != 0:
            sys.exit(f"bench_accuracy: {args.exp}: {resolved.stderr.strip()}")
        self.config = json.loads(resolved.stdout)
        self.exp_name = self.config["name"]
        numerics, mono = self.config["numerics"], self.config["monotonic"]
        self.defaults = {
            "dt_factor": numerics["dt_factor"],
            "rate": mono["strain_rate"],
            "density_scaling": numerics["density_scaling"],
            "skin_fraction": numerics["skin_fraction"],
        }
        self.csr = args.csr if args.csr is not None else self.config["cyclic"]["csr"]
        # Everything outside a setting that changes a result is in the names of the files, so
        # that a resumed study never picks up a run made by another binary (as make re-runs a
        # stage whose binary was rebuilt) or for other test conditions.
        spec_basis = digest({"exp": self.raw_config, "bin": [file_digest(self.tool(n)) for n in
                                                         ("dem-specimen", "dem-consolidate")]})
        self.basis = digest({"specimen": spec_basis, "strain": args.strain, "csr": self.csr,
                             "max_cycles": args.max_cycles, "sample_strain": args.sample_strain,
                             "bin": [file_digest(self.tool(n)) for n in
                                     ("dem-shear", "dem-cyclic")]})
        self.specimen = os.path.join(self.out, "specimen_%s-%s.h5" % (self.exp_name, spec_basis))
        self.consolidated = os.path.join(self.out,
                                         "consolidated_%s-%s.h5" % (self.exp_name, spec_basis))

    def tool(self, name):
        return os.path.join(self.bin, name)

    def run_stage(self, command, events, log_path=None):
        start = time.monotonic()
        result = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        elapsed = time.monotonic() - start
        if log_path:
            write_atomic(log_path, result.stderr)
        if result.returncode < 0:
            # Killed (Ctrl-C, a time limit): no result, so that a resumed study runs it again.
            raise KeyboardInterrupt("%s killed by signal %d" % (command[0], -result.returncode))
        if result.returncode != 0:
            lines = result.stderr.strip().splitlines()
            errors = [line for line in lines if ": error:" in line]
            raise RuntimeError("%s failed (%d): %s" % (
                os.path.basename(command[0]), result.returncode,
                errors[-1] if errors else lines[-1] if lines else "no message"))
        with open(events, encoding="utf-8") as f:
            event = json.loads(f.read().strip().splitlines()[-1])
        return event, elapsed

    def prepare_specimen(self):
        os.makedirs(self.out, exist_ok=True)
        with locked(self.consolidated + ".lock"):
            events = os.path.join(self.out, "events_%s.jsonl" % self.exp_name)
            if not os.path.exists(self.specimen):
                log("building the specimen", self.specimen)
                self.run_stage([self.tool("dem-specimen"), "--config", self.args.exp, "--out",
                                self.specimen, "--events", events], events)
            if not os.path.exists(self.consolidated):
                log("consolidating", self.consolidated)
                self.run_stage([self.tool("dem-consolidate"), "--config", self.args.exp, "--in",
                                self.specimen, "--out", self.consolidated, "--events", events],
                               events)
        info = json.loads(subprocess.run([self.tool("dem-inspect"), self.consolidated, "--json"],
                                         check=True, stdout=subprocess.PIPE, text=True).stdout)
        self.dt0 = info["dt"]  # s, at the experiment's dt_factor and density scaling
        self.p0 = info["p"]  # Pa

    def mean_diameter(self):
        spec = self.config["specimen"]
        d = np.array(spec["diameters"])
        w = np.array(spec["mass_fractions"])
        counts = w / d**3  # grains per unit mass in each class
        return float((counts * d).sum() / counts.sum())

    def time_step(self, s):
        """Expected time step (s): the critical estimate scales with sqrt(mass)."""
        return self.dt0 * (s.dt_factor / self.defaults["dt_factor"]) * math.sqrt(
            s.density_scaling / self.defaults["density_scaling"])

    def rate_at_p0(self, s):
        if not s.inertial:
            return s.rate
        rho = self.config["material"]["density"] * s.density_scaling
        return min(s.rate, s.target / (self.mean_diameter() * math.sqrt(rho / self.p0)))

    def sample_interval(self, s):
        """Steps per sample for --sample-strain of shear at the rate expected at p'0, so that
        every setting's curve has the same resolution in strain."""
        strain_per_step = self.rate_at_p0(s) * self.time_step(s)
        return max(1, int(round(self.args.sample_strain / strain_per_step)))

    def overrides(self, s, test):
        sets = {
            "numerics.dt_factor": s.dt_factor,
            "numerics.density_scaling": s.density_scaling,
            "numerics.skin_fraction": s.skin_fraction,
            "numerics.sample_interval": self.sample_interval(s),
            "numerics.threads": 1,
            # The bench measures the error of fast settings instead of refusing them.
            "numerics.max_inertial_number": 1.0,
        }
        section = "monotonic" if test == "mono" else "cyclic"
        sets[section + ".strain_rate"] = s.rate
        sets[section + ".rate_mode"] = "inertial" if s.inertial else "fixed"
        if s.inertial:
            sets[section + ".target_inertial_number"] = s.target
        if test == "mono":
            sets["monotonic.max_strain"] = self.args.strain
        else:
            sets["cyclic.cycles"] = self.args.max_cycles
            sets["cyclic.csr"] = self.csr
            sets["cyclic.stop_at_liquefaction"] = True
        args = []
        for key, value in sets.items():
            args += ["--set", "%s=%s" % (key, json.dumps(value))]
        return args

    def run_dir(self, s, test):
        return os.path.join(self.out, "runs", "%s-%s-%s" % (test, s.name, self.basis))

    def run_test(self, s, test, wait=True):
        """Runs one test of one setting unless its result is there; returns the result, or
        None when wait is False and another invocation is running that test."""
        folder = self.run_dir(s, test)
        result_path = os.path.join(folder, "result.json")
        os.makedirs(os.path.dirname(folder), exist_ok=True)
        with locked(folder + ".lock", wait) as held:
            if not held:
                return None
            if os.path.exists(result_path):
                with open(result_path, encoding="utf-8") as f:
                    result = json.load(f)
                result["checkpoint"] = os.path.join(folder, "out.h5")
                return result
            os.makedirs(folder, exist_ok=True)
            checkpoint = os.path.join(folder, "out.h5")
            events = os.path.join(folder, "events.jsonl")
            for stale in (checkpoint, events):
                if os.path.exists(stale):
                    os.remove(stale)
            if test == "mono":
                command = [self.tool("dem-shear"), "--monotonic", "+"]
            else:
                command = [self.tool("dem-cyclic")]
            command += ["--config", self.args.exp, "--in", self.consolidated, "--out",
                        checkpoint, "--events", events] + self.overrides(s, test)
            log("running", test, s.name)
            result = {"setting": s.name, "test": test, "command": command,
                      "checkpoint": checkpoint}
            try:
                event, elapsed = self.run_stage(command, events, os.path.join(folder,
                                                                              "stderr.log"))
                result.update(status="ok", wall_s=event["wall_s"], process_wall_s=elapsed,
                              steps=event["steps"], summary=event.get("summary", {}))
                log("done", test, s.name, "%.1f s" % event["wall_s"])
            except RuntimeError as e:
                # A setting that blows up (a guard trip) is a result too: infinite error.
                result.update(status="failed", reason=str(e))
                log("FAILED", test, s.name, str(e))
            write_atomic(result_path, json.dumps(result, indent=1) + "\n")
            return result

    def extract_series(self, result):
        """The run's series as CSV (dem-series), made once. A failure of the tool stops the
        study without touching the run's result, so a later call only extracts again."""
        csv_path = os.path.join(os.path.dirname(result["checkpoint"]), "series.csv")
        if not os.path.exists(csv_path):
            tmp = csv_path + ".tmp.%d.csv" % os.getpid()
            done = subprocess.run([self.tool("dem-series"), result["checkpoint"], "--csv", tmp],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if done.returncode != 0:
                sys.exit("bench-accuracy: dem-series failed (%d) on %s: %s" % (
                    done.returncode, result["checkpoint"], done.stderr.strip()[-300:]))
            os.replace(tmp, csv_path)
        result["series"] = csv_path


# ----------------------------------------------------------------------------- errors


def last_segment(path):
    """Columns of the last stage in a dem-series CSV, as float arrays."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    header, rows = rows[0], rows[1:]
    segment = header.index("segment")
    last = rows[-1][segment]
    rows = [r for r in rows if r[segment] == last]
    return {name: np.array([float(r[k]) for r in rows]) for k, name in enumerate(header)
            if name not in ("stage", "segment")}


def monotone(x, *ys):
    """Drops samples where x does not increase (repeated samples at a stop)."""
    keep = np.concatenate([[True], np.diff(x) > 0])
    return (x[keep],) + tuple(y[keep] for y in ys)


def strain_path(gamma):
    return np.concatenate([[0.0], np.cumsum(np.abs(np.diff(gamma)))])


def curve(result, test):
    """(abscissa, tau, p'): gamma for mono, the loading cycle N for cyclic (see the top)."""
    s = last_segment(result["series"])
    gamma, tau, p = s["strain_zx"], s["tau"], s["p"]
    if test == "mono":
        return monotone(gamma, tau, p)
    path = strain_path(gamma)
    # Each reversal is sampled at its own step (dem-cyclic samples there).
    knots = [0]
    for r in result["summary"].get("reversals", []):
        hits = np.nonzero(s["step"] >= r["step"])[0]
        if len(hits) and path[hits[0]] > path[knots[-1]]:
            knots.append(int(hits[0]))
    if len(knots) < 2:  # not one reversal: fall back to the strain path
        return monotone(path, tau, p)
    end = knots[-1] + 1
    cycle = np.interp(path[:end], path[knots], 0.5 * np.arange(len(knots)))
    return monotone(cycle, tau[:end], p[:end])


def curve_error(result, reference, test, points=500):
    x, tau, p = curve(result, test)
    xr, taur, pr = curve(reference, test)
    end = min(x[-1], xr[-1])
    if not end > 0:
        return math.inf, math.inf
    grid = np.linspace(0.0, end, points)
    scale = np.max(np.abs(taur))
    e_tau = np.sqrt(np.mean((np.interp(grid, x, tau) - np.interp(grid, xr, taur))**2)) / scale
    e_p = np.sqrt(np.mean((np.interp(grid, x, p) - np.interp(grid, xr, pr))**2)) / scale
    return float(e_tau), float(e_p)


def liquefaction(result):
    """(N_liq in cycles, strain path to liquefaction), NaN when not reached."""
    h = result["summary"].get("half_cycles_to_initial_liquefaction", -1)
    if h is None or h < 0:
        return math.nan, math.nan
    s = last_segment(result["series"])
    return h / 2.0, float(strain_path(s["strain_zx"])[-1])


def pareto(points):
    """Indices of the points (time, error) that no other point beats in both."""
    front = []
    for i, (t, e) in enumerate(points):
        if not (math.isfinite(t) and math.isfinite(e)):
            continue
        dominated = any((t2 <= t and e2 <= e and (t2 < t or e2 < e))
                        for j, (t2, e2) in enumerate(points) if j != i)
        if not dominated:
            front.append(i)
    return front


# ----------------------------------------------------------------------------- report


def analyse(bench, settings, results):
    ref = settings[0]
    ref_mono, ref_cyc = results[(ref.name, "mono")], results[(ref.name, "cyclic")]
    if ref_mono["status"] != "ok" or ref_cyc["status"] != "ok":
        sys.exit("bench-accuracy: the reference setting failed; nothing to compare against")
    n_ref, path_ref = liquefaction(ref_cyc)
    rows = []
    for s in settings:
        mono, cyc = results[(s.name, "mono")], results[(s.name, "cyclic")]
        row = {"setting": s.name, "role": s.role, "varied": s.varied,
               "rate_mode": "inertial" if s.inertial else "fixed", "dt_factor": s.dt_factor,
               "strain_rate_per_s": s.rate,
               "target_inertial_number": s.target if s.inertial else "",
               "density_scaling": s.density_scaling, "skin_fraction": s.skin_fraction,
               "sample_interval_steps": bench.sample_interval(s)}
        ok = mono["status"] == "ok" and cyc["status"] == "ok"
        row["status"] = "ok" if ok else "failed: " + "; ".join(
            r.get("reason", "") for r in (mono, cyc) if r["status"] != "ok")
        row["wall_mono_s"] = mono.get("wall_s", math.nan)
        row["wall_cyclic_s"] = cyc.get("wall_s", math.nan)
        row["wall_s"] = row["wall_mono_s"] + row["wall_cyclic_s"]
        row["steps_mono"] = mono.get("steps", "")
        row["steps_cyclic"] = cyc.get("steps", "")
        e = {}
        if mono["status"] == "ok":
            e["tau_mono"], e["p_mono"] = curve_error(mono, ref_mono, "mono")
        if cyc["status"] == "ok":
            e["tau_cyclic"], e["p_cyclic"] = curve_error(cyc, ref_cyc, "cyclic")
        for k in ("tau_mono", "p_mono", "tau_cyclic", "p_cyclic"):
            row["err_" + k] = e.get(k, math.inf)
        row["err_mono"] = max(row["err_tau_mono"], row["err_p_mono"])
        row["err_cyclic"] = max(row["err_tau_cyclic"], row["err_p_cyclic"])
        row["error"] = max(row["err_mono"], row["err_cyclic"])
        n_liq, path_liq = liquefaction(cyc) if cyc["status"] == "ok" else (math.nan, math.nan)
        row["cycles_to_liquefaction"] = n_liq
        row["strain_path_to_liquefaction"] = path_liq
        row["dcycles"] = n_liq - n_ref  # NaN when either did not liquefy
        row["ok"] = ok
        rows.append(row)
    floors = chaos_floors(rows)
    for row in rows:
        tol_mono = max(bench.args.tolerance, floors["mono"])
        tol_cyclic = max(bench.args.tolerance, floors["cyclic"])
        max_dn = max(bench.args.max_dcycles, floors["dcycles"])
        liq_ok = (math.isnan(n_ref) and math.isnan(row["cycles_to_liquefaction"])) or \
            abs(row["dcycles"]) <= max_dn
        row["meets_tolerance"] = bool(row.pop("ok") and row["err_mono"] <= tol_mono and
                                      row["err_cyclic"] <= tol_cyclic and liq_ok)
    front = set(pareto([(r["wall_s"], r["error"]) for r in rows]))
    for i, r in enumerate(rows):
        r["pareto"] = i in front
    return rows, n_ref, floors


def choose(rows):
    """(chosen, closest): the fastest setting within the tolerances that is a setting to choose
    (the reference and its replica are the yardstick, not choices), or None; and the most
    accurate such setting that ran, for when none is within them."""
    candidates = [r for r in rows if r["role"] not in ("reference", "replica")]
    passing = [r for r in candidates if r["meets_tolerance"]]
    chosen = min(passing, key=lambda r: r["wall_s"]) if passing else None
    ran = [r for r in candidates if r["status"] == "ok"]
    closest = min(ran, key=lambda r: (r["error"], r["wall_s"])) if ran else None
    return chosen, closest


def chaos_floors(rows):
    """The replica's errors (0 without one): what a change that should not matter does."""
    replica = next((r for r in rows if r["role"] == "replica" and r["status"] == "ok"), None)
    if replica is None:
        return {"mono": 0.0, "cyclic": 0.0, "dcycles": 0.0, "replica": None}
    dn = replica["dcycles"]
    return {"mono": replica["err_mono"], "cyclic": replica["err_cyclic"],
            "dcycles": 0.0 if math.isnan(dn) else abs(dn), "replica": replica["setting"]}


def write_csv(path, rows):
    columns = list(rows[0].keys())
    tmp = "%s.tmp.%d" % (path, os.getpid())
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("%.6g" % v if isinstance(v, float) else v) for k, v in r.items()})
    os.replace(tmp, path)


def plot(path, rows, tolerance, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    floor = 1e-4  # the reference's own error (0) is drawn here
    panels = [("wall_s", "error", "both tests (error = max)"),
              ("wall_mono_s", "err_mono", "monotonic shear"),
              ("wall_cyclic_s", "err_cyclic", "cyclic to liquefaction")]
    for ax, (tkey, ekey, label) in zip(axes, panels):
        pts = [(r[tkey], max(r[ekey], floor)) for r in rows]
        front = pareto(pts)
        for r, (t, e) in zip(rows, pts):
            if not (math.isfinite(t) and math.isfinite(e)):
                continue
            marker, colour = ("^", "tab:red") if r["rate_mode"] == "inertial" else (
                ("*", "k") if r["role"] == "reference" else ("o", "tab:blue"))
            ax.scatter(t, e, marker=marker, color=colour, s=60 if marker != "*" else 120,
                       zorder=3)
            ax.annotate(r["setting"].replace("_", " "), (t, e), fontsize=6,
                        xytext=(3, 3), textcoords="offset points")
        fp = sorted(pts[i] for i in front)
        if fp:
            ax.step([p[0] for p in fp], [p[1] for p in fp], where="post", color="tab:green",
                    lw=1.5, zorder=2, label="Pareto front")
        ax.axhline(tolerance, color="gray", ls="--", lw=1, label="error = %g" % tolerance)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("error (RMS / peak |tau_ref|)")
        ax.set_title(label)
    handles = [plt.Line2D([], [], marker="o", color="tab:blue", ls="", label="fixed rate"),
               plt.Line2D([], [], marker="^", color="tab:red", ls="", label="inertial rate"),
               plt.Line2D([], [], marker="*", color="k", ls="", ms=10,
                          label="reference (error drawn at 1e-4)"),
               plt.Line2D([], [], color="tab:green", label="Pareto front"),
               plt.Line2D([], [], color="gray", ls="--", label="tolerance")]
    axes[0].legend(handles=handles, fontsize=7, loc="lower left")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    tmp = "%s.tmp.%d.png" % (path, os.getpid())
    fig.savefig(tmp, dpi=130)
    os.replace(tmp, path)


def plan(bench, settings, args):
    cost = args.step_cost
    if cost is None:  # seconds per step of the runs already done here
        done = []
        for s in settings:
            for test in ("mono", "cyclic"):
                path = os.path.join(bench.run_dir(s, test), "result.json")
                if os.path.exists(path):
                    with open(path, encoding="utf-8") as f:
                        r = json.load(f)
                    if r["status"] == "ok" and r["steps"]:
                        done.append((r["wall_s"], r["steps"]))
        cost = sum(w for w, _ in done) / sum(n for _, n in done) if done else 1.5e-4
    total = 0.0
    print("%-34s %11s %11s %9s" % ("setting", "steps_mono", "steps_cyc", "est_s"))
    for s in settings:
        per_strain = 1.0 / (bench.rate_at_p0(s) * bench.time_step(s))  # steps per unit strain
        mono, cyc = args.strain * per_strain, args.cyclic_path * per_strain
        total += (mono + cyc) * cost
        print("%-34s %11.3g %11.3g %9.0f" % (s.name, mono, cyc, (mono + cyc) * cost))
    print("%d runs; estimated %.0f s = %.1f h of stage time at %.3g s/step (one run at a time; "
          "inertial runs slow down as p' falls, so theirs is a lower bound)"
          % (2 * len(settings), total, total / 3600, cost))


def main():
    env = os.environ.get
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exp", default=env("BENCH_EXP_FILE", "experiments/accuracy.json"),
                    help="experiment file of the specimen and the defaults")
    ap.add_argument("--bin", default=env("BIN", "build/bin"), help="folder of the stage binaries")
    ap.add_argument("--out", default=env("BENCH_OUT", "runs/bench-accuracy"),
                    help="folder of the specimen, the runs and the results")
    ap.add_argument("--grid", default=env("BENCH_GRID", "full"), choices=sorted(GRIDS),
                    help="knob values: full, or smoke (a check of the machinery)")
    ap.add_argument("--jobs", type=int, default=int(env("BENCH_JOBS", "1")),
                    help="runs side by side (1 gives the cleanest wall times)")
    ap.add_argument("--strain", type=float, default=env("BENCH_STRAIN"),
                    help="monotonic shear strain gamma_zx (fraction; full grid 0.05, smoke 0.01)")
    ap.add_argument("--max-cycles", type=int, default=env("BENCH_MAX_CYCLES"),
                    help="cycles after which a cyclic run stops if it has not liquefied "
                    "(full grid 30, smoke 10)")
    ap.add_argument("--csr", type=float, default=float(env("BENCH_CSR")) if env("BENCH_CSR")
                    else None, help="cyclic stress ratio (default: the experiment's)")
    ap.add_argument("--sample-strain", type=float,
                    default=float(env("BENCH_SAMPLE_STRAIN", "2e-5")),
                    help="shear strain between two samples at the rate at p'0 (fraction)")
    ap.add_argument("--tolerance", type=float, default=float(env("BENCH_TOLERANCE", "0.01")),
                    help="largest error of an acceptable setting (dimensionless)")
    ap.add_argument("--max-dcycles", type=float, default=float(env("BENCH_MAX_DCYCLES", "0.5")),
                    help="largest |dN_liq| of an acceptable setting (cycles)")
    ap.add_argument("--plan", action="store_true",
                    help="only build the specimen and print the runs with estimated steps and "
                    "wall times")
    ap.add_argument("--step-cost", type=float, default=None,
                    help="wall time per step (s) for --plan; default: measured on the runs "
                    "already finished in --out, else 1.5e-4 (1,000 grains, one core)")
    ap.add_argument("--cyclic-path", type=float, default=0.1,
                    help="strain path sum |d gamma| to liquefaction assumed by --plan (fraction)")
    args = ap.parse_args()
    preset = {"full": (0.05, 30), "smoke": (0.01, 10)}[args.grid]
    args.strain = float(args.strain) if args.strain is not None else preset[0]
    args.max_cycles = int(args.max_cycles) if args.max_cycles is not None else preset[1]

    bench = Bench(args)
    bench.prepare_specimen()
    settings = build_grid(GRIDS[args.grid], bench.defaults)
    jobs = [(s, t) for s in settings for t in ("mono", "cyclic")]
    if args.plan:
        plan(bench, settings, args)
        return
    log("%d settings, %d runs, %d at a time, into %s" % (len(settings), len(jobs), args.jobs,
                                                         bench.out))
    results = {}
    # First the runs no other invocation is busy with, then wait for the ones that were.
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {pool.submit(bench.run_test, s, t, False): (s, t) for s, t in jobs}
        busy = []
        for f in concurrent.futures.as_completed(futures):
            s, t = futures[f]
            if f.result() is None:
                busy.append((s, t))
            else:
                results[(s.name, t)] = f.result()
        if busy:
            log("waiting for %d runs another invocation is making" % len(busy))
        futures = {pool.submit(bench.run_test, s, t): (s.name, t) for s, t in busy}
        for f in concurrent.futures.as_completed(futures):
            results[futures[f]] = f.result()

    for r in results.values():
        if r["status"] == "ok":
            bench.extract_series(r)
    rows, n_ref, floors = analyse(bench, settings, results)
    write_csv(os.path.join(bench.out, "accuracy.csv"), rows)
    title = ("%s: monotonic to %g %%, cyclic CSR %g to liquefaction (reference %s, N_liq = %s)"
             % (bench.exp_name, 100 * args.strain, bench.csr, settings[0].name,
                "not reached" if math.isnan(n_ref) else "%g" % n_ref))
    plot(os.path.join(bench.out, "accuracy.png"), rows, args.tolerance, title)

    print("%-34s %9s %9s %9s %9s %6s %s" % ("setting", "wall_s", "err_mono", "err_cyc",
                                             "error", "dN", "flags"))
    for r in rows:
        flags = " ".join(f for f, on in (("pareto", r["pareto"]), ("ok<=tol", r["meets_tolerance"]),
                                          (r["role"], r["role"] in ("reference", "replica",
                                                                    "default")))
                         if on)
        print("%-34s %9.1f %9.2e %9.2e %9.2e %6s %s" % (
            r["setting"], r["wall_s"], r["err_mono"], r["err_cyclic"], r["error"],
            "-" if math.isnan(r["dcycles"]) else "%+g" % r["dcycles"],
            flags if r["status"] == "ok" else r["status"]))
    chosen, closest = choose(rows)
    fixed = [r for r in rows if r["rate_mode"] == "fixed" and r["status"] == "ok"]
    verdicts = {}
    for r in rows:
        if r["rate_mode"] != "inertial" or r["status"] != "ok":
            continue
        beaters = [f["setting"] for f in fixed
                   if f["wall_s"] <= r["wall_s"] and f["error"] <= r["error"]]
        verdicts[r["setting"]] = beaters
    # Without a setting within the tolerances the most accurate one is described instead,
    # under "closest", and "chosen" is null.
    described = chosen or closest
    if described is None:
        sys.exit("bench-accuracy: no setting besides the reference and its replica ran")
    choice = {
        "chosen": chosen["setting"] if chosen else None,
        "closest": closest["setting"] if closest else None,
        "numerics.dt_factor": described["dt_factor"],
        "numerics.density_scaling": described["density_scaling"],
        "numerics.skin_fraction": described["skin_fraction"],
        "rate_mode": described["rate_mode"],
        "strain_rate_per_s": described["strain_rate_per_s"],
        "target_inertial_number": described["target_inertial_number"],
        "error": described["error"], "wall_s": described["wall_s"],
        "dcycles": described["dcycles"],
        "tolerance": args.tolerance, "max_dcycles": args.max_dcycles,
        "chaos_floor": floors,
        "reference": settings[0].name, "grid": args.grid, "experiment": bench.exp_name,
        "inertial_dominated_by_fixed": verdicts,
    }
    write_atomic(os.path.join(bench.out, "accuracy.json"), json.dumps(choice, indent=1) + "\n")
    print("\nchaos floor (replica %s): monotonic %.2e, cyclic %.2e, |dN| %g" % (
        floors["replica"], floors["mono"], floors["cyclic"], floors["dcycles"]))
    criterion = ("each test's error <= max(%g, its floor) and |dN| <= max(%g, the floor's)"
                 % (args.tolerance, args.max_dcycles))
    if chosen:
        print("chosen defaults (the fastest setting with %s): %s" % (criterion, chosen["setting"]))
    else:
        print("no setting besides the reference's replica has %s; the most accurate: %s"
              % (criterion, described["setting"]))
    print("  numerics.dt_factor = %g, numerics.density_scaling = %g, numerics.skin_fraction = %g,"
          " rate_mode = %s, strain_rate = %g 1/s%s; error %.2e, dN %+g, wall %.1f s" % (
              described["dt_factor"], described["density_scaling"], described["skin_fraction"],
              described["rate_mode"], described["strain_rate_per_s"],
              (", target_inertial_number = %g" % described["target_inertial_number"])
              if described["rate_mode"] == "inertial" else "", described["error"],
              described["dcycles"], described["wall_s"]))
    for name, beaters in verdicts.items():
        print("  inertial %s: %s" % (name, ("beaten by fixed " + ", ".join(beaters)) if beaters
                                     else "no fixed-rate setting is both faster and as accurate"))
    print("wrote", os.path.join(bench.out, "accuracy.csv"), "and accuracy.png")


if __name__ == "__main__":
    main()
