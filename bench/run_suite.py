#!/usr/bin/env python3
"""The benchmark suite behind `make bench`.

Runs dem-bench on both shared packings with 1 and 2 threads, then the feature table (what each
part of the contact law and the energy ledger costs) and the Verlet skin sweep (listed pairs and
rebuilds against time) on the larger packing with 1 thread.
Writes bench/results.json and replaces the table between the markers in README.md.
Timings need a quiet machine: the suite prints the load average it started with. The throughput
runs are interleaved (round r runs every packing and thread count once), so that a host whose
speed drifts during the suite slows all of them alike, and the suite measures how far the host
gave two full cores (two processes of a pure arithmetic loop against one).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

BEGIN = "<!-- bench-table:begin -->"
END = "<!-- bench-table:end -->"


SKINS = (0.01, 0.02, 0.03, 0.04, 0.05, 0.08)  # fractions of the mean grain diameter


def run_bench(binary, packing, steps, threads, repeats, features="full", energy="on", skin=None):
    cmd = [binary, "--packing", packing, "--steps", str(steps), "--threads", str(threads),
           "--repeats", str(repeats), "--features", features, "--energy", energy, "--json"]
    if skin is not None:
        cmd += ["--skin", str(skin)]
    print("  " + " ".join(os.path.relpath(c) if os.path.exists(c) else c for c in cmd),
          file=sys.stderr, flush=True)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def interleaved(binary, packings, steps, rounds):
    """One dem-bench repeat per (packing, threads) per round; figures over the rounds."""
    runs = {}
    for _ in range(rounds):
        for packing in packings:
            for threads in (1, 2):
                runs.setdefault((packing, threads), []).append(
                    run_bench(binary, packing, steps, threads, 1))
    out = []
    for (packing, threads), rs in runs.items():
        r = dict(rs[0])
        r["repeats"] = len(rs)
        for key in ("ns_per_contact_step", "ns_per_particle_step", "wall_s"):
            values = sorted(x[key] for x in rs)
            r[key] = values[len(values) // 2] if len(values) % 2 else 0.5 * (
                values[len(values) // 2 - 1] + values[len(values) // 2])
            if key != "wall_s":
                r[key + "_min"], r[key + "_max"] = values[0], values[-1]
        for key in ("contacts", "pairs", "rebuilds"):
            r[key] = sum(x[key] for x in rs) / len(rs)
        out.append(r)
    return out


def arithmetic_loop(_):
    x = 1.0
    for _ in range(5_000_000):
        x = x * 0.999999 + 1e-7
    return x


def two_core_ratio():
    """Time of one pure-arithmetic process over that of two side by side (2.0: two full cores)."""
    import multiprocessing as mp
    import time

    def timed(n):
        start = time.perf_counter()
        with mp.Pool(n) as pool:
            pool.map(arithmetic_loop, range(n))
        return time.perf_counter() - start
    one = min(timed(1) for _ in range(2))
    two = min(timed(2) for _ in range(2))
    return 2.0 * one / two


def fmt(r, key):
    return "%.1f (%.1f–%.1f)" % (r[key], r[key + "_min"], r[key + "_max"])


def table(results):
    rows = ["| packing | threads | ns / particle-step | ns / contact-step | speed-up | contacts |",
            "|---|---|---|---|---|---|"]
    one = {}
    for r in results["throughput"]:
        name = os.path.basename(r["packing"]).replace(".csv", "")
        if r["threads"] == 1:
            one[name] = r
        base = one.get(name, r)
        speedup = "%.2f× (fastest %.2f×)" % (
            base["ns_per_contact_step"] / r["ns_per_contact_step"],
            base["ns_per_contact_step_min"] / r["ns_per_contact_step_min"])
        rows.append("| %s | %d | %s | %s | %s | %.0f |" % (
            name, r["threads"], fmt(r, "ns_per_particle_step"), fmt(r, "ns_per_contact_step"),
            speedup, r["contacts"]))
    rows += ["", "| features (N20000, 1 thread) | ns / contact-step | vs full |", "|---|---|---|"]
    full = next(r["ns_per_contact_step"] for r in results["features"]
                if r["features"] == "full" and r["energy_ledger"])
    for r in results["features"]:
        label = r["features"] + ("" if r["energy_ledger"] else ", energy ledger off")
        rows.append("| %s | %s | %.2f |" % (label, fmt(r, "ns_per_contact_step"),
                                            r["ns_per_contact_step"] / full))
    rows += ["", "| skin / mean diameter (N20000, 1 thread) | listed pairs | rebuilds | "
             "ns / contact-step |", "|---|---|---|---|"]
    for skin, r in zip(SKINS, results.get("skins", [])):
        rows.append("| %.2f | %.0f | %d | %s |" % (skin, r["pairs"], r["rebuilds"],
                                                  fmt(r, "ns_per_contact_step")))
    meta = results["machine"]
    rows += ["", "Median of %d interleaved rounds (throughput) or %d repeats (features, skins) "
             "of %d steps (min–max), %s, load average %.2f at the start, %s. Host check: two "
             "arithmetic processes ran %.2f× as fast as one (2.00: two full cores)." % (
                 results["rounds"], results["repeats"], results["steps"], meta["cpu"], meta["load_average"],
                 meta["date"], meta["two_core_ratio"])]
    return "\n".join(rows)


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip() + ", %d cores" % os.cpu_count()
    except OSError:
        pass
    return "unknown CPU"


def write_atomically(path, text):
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True, help="dem-bench executable")
    ap.add_argument("--shared", required=True, help="the shared folder (holds bench/*.csv)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=5,
                    help="interleaved rounds of the throughput runs (1 and 2 threads)")
    ap.add_argument("--out", default="bench/results.json")
    ap.add_argument("--readme", default="README.md")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    print("bench: load average %.2f at the start (timings need a quiet machine)" % load,
          file=sys.stderr)
    packings = [os.path.join(args.shared, "bench", p + ".csv")
                for p in ("packing_N4000", "packing_N20000")]
    results = {"steps": args.steps, "repeats": args.repeats, "rounds": args.rounds,
               "throughput": [], "features": [],
               "skins": [],
               "machine": {"cpu": cpu_name(), "load_average": load,
                           "date": subprocess.run(["date", "-u", "+%Y-%m-%d"],
                                                  capture_output=True, text=True).stdout.strip()}}
    results["throughput"] = interleaved(args.bin, packings, args.steps, args.rounds)
    for features, energy in (("full", "on"), ("full", "off"), ("no-rolling", "on"),
                             ("no-dashpots", "on"), ("plain", "on")):
        results["features"].append(
            run_bench(args.bin, packings[1], args.steps, 1, args.repeats, features, energy))
    for skin in SKINS:
        results["skins"].append(
            run_bench(args.bin, packings[1], args.steps, 1, args.repeats, skin=skin))
    results["machine"]["two_core_ratio"] = two_core_ratio()
    write_atomically(args.out, json.dumps(results, indent=2) + "\n")
    text = table(results)
    print(text)
    if os.path.exists(args.readme):
        readme = open(args.readme).read()
        if BEGIN in readme and END in readme:
            head, rest = readme.split(BEGIN, 1)
            _, tail = rest.split(END, 1)
            write_atomically(args.readme, head + BEGIN + "\n" + text + "\n" + END + tail)
            print("bench: table written to %s, figures to %s" % (args.readme, args.out),
                  file=sys.stderr)


if __name__ == "__main__":
    main()
