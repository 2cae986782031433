#!/usr/bin/env python3
"""The benchmark suite behind `make bench`.

Runs dem-bench on both shared packings with 1 and 2 threads, then the feature table (what each
part of the contact law and the energy ledger costs) and the Verlet skin sweep (listed pairs and
rebuilds against time) on the larger packing with 1 thread.
Writes bench/results.json and replaces the table between the markers in README.md.
Timings need a quiet machine: the suite prints the load average it started with.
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


def fmt(r, key):
    return "%.1f (%.1f–%.1f)" % (r[key], r[key + "_min"], r[key + "_max"])


def table(results):
    rows = ["| packing | threads | ns / particle-step | ns / contact-step | speed-up | contacts |",
            "|---|---|---|---|---|---|"]
    one = {}
    for r in results["throughput"]:
        name = os.path.basename(r["packing"]).replace(".csv", "")
        if r["threads"] == 1:
            one[name] = r["ns_per_contact_step"]
        speedup = one.get(name, r["ns_per_contact_step"]) / r["ns_per_contact_step"]
        rows.append("| %s | %d | %s | %s | %.2f× | %.0f |" % (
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
    rows += ["", "Median of %d repeats of %d steps (min–max), %s, load average %.2f at the start, "
             "%s." % (results["repeats"], results["steps"], meta["cpu"], meta["load_average"],
                      meta["date"])]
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
    ap.add_argument("--out", default="bench/results.json")
    ap.add_argument("--readme", default="README.md")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    print("bench: load average %.2f at the start (timings need a quiet machine)" % load,
          file=sys.stderr)
    packings = [os.path.join(args.shared, "bench", p + ".csv")
                for p in ("packing_N4000", "packing_N20000")]
    results = {"steps": args.steps, "repeats": args.repeats, "throughput": [], "features": [],
               "skins": [],
               "machine": {"cpu": cpu_name(), "load_average": load,
                           "date": subprocess.run(["date", "-u", "+%Y-%m-%d"],
                                                  capture_output=True, text=True).stdout.strip()}}
    for packing in packings:
        for threads in (1, 2):
            results["throughput"].append(
                run_bench(args.bin, packing, args.steps, threads, args.repeats))
    for features, energy in (("full", "on"), ("full", "off"), ("no-rolling", "on"),
                             ("no-dashpots", "on"), ("plain", "on")):
        results["features"].append(
            run_bench(args.bin, packings[1], args.steps, 1, args.repeats, features, energy))
    for skin in SKINS:
        results["skins"].append(
            run_bench(args.bin, packings[1], args.steps, 1, args.repeats, skin=skin))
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
