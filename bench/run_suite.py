#!/usr/bin/env python3
"""The benchmark suite behind `make bench`.

Runs dem-bench on both shared packings with 1 and 2 threads, then the feature table (what each
part of the contact law and the energy ledger costs) and the Verlet skin sweep (listed pairs and
rebuilds against time) on the larger packing with 1 thread, and the cost against size: one
thread on N4000, N20000 and N160000 (the N20000 packing tiled 2 x 2 x 2 by the shared
tile_packing.py), interleaved, with a quarter of the steps on N160000.
Writes bench/results.json and replaces the table between the markers in docs/performance.md.
Timings need a quiet machine: the suite prints the load average it started with. The throughput
runs are interleaved (round r runs every packing and thread count once), so that a host whose
speed drifts during the suite slows all of them alike, and each round starts with dem-host-check,
which measures what the host gives two threads right then: the work two threads of independent
vector multiply-adds get done against one (2.0: two full cores; about 1.0: the two vCPUs are the
hardware threads of one core, as a virtual machine's may be for minutes), the same for streaming,
the cache-line round trip between them, and how much slower one CPU is than the other alone.
A speed-up is only worth what the host check of its rounds says.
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


def run_bench(binary, packing, steps, threads, repeats, features="full", energy="on", skin=None,
              input_flag="--packing", rate=None):
    """One dem-bench run, its JSON; input_flag "--checkpoint" times a stage's checkpoint."""
    cmd = [binary, input_flag, packing, "--steps", str(steps), "--threads", str(threads),
           "--repeats", str(repeats), "--features", features, "--energy", energy, "--json"]
    if skin is not None:
        cmd += ["--skin", str(skin)]
    if rate is not None:
        cmd += ["--rate", str(rate)]
    print("  " + " ".join(os.path.relpath(c) if os.path.exists(c) else c for c in cmd),
          file=sys.stderr, flush=True)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def host_check(binary):
    out = subprocess.run([binary], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def median(values):
    v = sorted(values)
    return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])


def interleaved(binary, checker, packings, steps, rounds, **bench_args):
    """One dem-bench repeat per (packing, threads) per round, each round after a host check;
    figures over the rounds (with every round's state hash), and the host checks. bench_args
    go to run_bench (input_flag, rate)."""
    runs = {}
    hosts = []
    for _ in range(rounds):
        hosts.append(host_check(checker))
        for packing in packings:
            for threads in (1, 2):
                runs.setdefault((packing, threads), []).append(
                    run_bench(binary, packing, steps, threads, 1, **bench_args))
    out = []
    for (packing, threads), rs in runs.items():
        r = dict(rs[0])
        r["repeats"] = len(rs)
        for key in ("ns_per_contact_step", "ns_per_particle_step", "wall_s"):
            values = sorted(x[key] for x in rs)
            r[key] = median(values)
            r[key + "_per_round"] = [x[key] for x in rs]
            if key != "wall_s":
                r[key + "_min"], r[key + "_max"] = values[0], values[-1]
        for key in ("contacts", "pairs", "rebuilds"):
            r[key] = sum(x[key] for x in rs) / len(rs)
        r["state_hash_per_round"] = [x["state_hash"] for x in rs]
        out.append(r)
    return out, hosts


def tiled_packing(shared, folder):
    """The N160000 packing: packing_N20000 tiled 2 x 2 x 2 by the shared script."""
    out = os.path.join(folder, "packing_N160000.csv")
    subprocess.run([sys.executable, os.path.join(shared, "bench", "tile_packing.py"),
                    os.path.join(shared, "bench", "packing_N20000.csv"), "2", out], check=True)
    return out


def size_curve(binary, packings, steps, rounds):
    """One thread on each packing, a round at a time; the last (largest) packing runs a quarter
    of the steps. Median ns per contact-step over the rounds, with min and max."""
    runs = {p: [] for p in packings}
    for _ in range(rounds):
        for k, packing in enumerate(packings):
            n = max(steps // 4, 100) if k == len(packings) - 1 else steps
            runs[packing].append(run_bench(binary, packing, n, 1, 1))
    out = []
    for packing, rs in runs.items():
        values = sorted(x["ns_per_contact_step"] for x in rs)
        out.append({"packing": packing, "steps": rs[0]["steps"],
                    "particles": rs[0].get("particles"), "contacts": rs[0]["contacts"],
                    "ns_per_contact_step": median(values), "ns_per_contact_step_min": values[0],
                    "ns_per_contact_step_max": values[-1]})
    return out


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
        # Per round: the two thread counts ran within seconds of each other, under the host
        # state of that round's check.
        rounds = [a / b for a, b in zip(base["ns_per_contact_step_per_round"],
                                        r["ns_per_contact_step_per_round"])]
        speedup = "%.2f× (rounds: %s)" % (
            base["ns_per_contact_step"] / r["ns_per_contact_step"],
            " ".join("%.2f" % x for x in rounds))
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
    if results.get("sizes"):
        rows += ["", "| cost against size (1 thread) | contacts | ns / contact-step | "
                 "vs N20000 |", "|---|---|---|---|"]
        reference = next((r["ns_per_contact_step"] for r in results["sizes"]
                          if "N20000" in r["packing"]), None)
        for r in results["sizes"]:
            name = os.path.basename(r["packing"]).replace(".csv", "")
            rows.append("| %s | %.0f | %s | %s |" % (
                name, r["contacts"], fmt(r, "ns_per_contact_step"),
                "%.2f×" % (r["ns_per_contact_step"] / reference) if reference else ""))
    meta = results["machine"]
    ratios = [h["two_thread_throughput_ratio"] for h in results["host_checks"]]
    bandwidths = [h["two_thread_bandwidth_ratio"] for h in results["host_checks"]]
    trips = [h["cache_line_round_trip_ns"] for h in results["host_checks"]]
    evenness = [h["slower_cpu_relative_speed"] for h in results["host_checks"]]
    rows += ["", "Median of %d interleaved rounds (throughput) or %d repeats (features, skins) "
             "of %d steps (min–max), %s, load average %.2f at the start, %s. Host check before "
             "each round (`dem-host-check`): two threads of independent vector multiply-adds did "
             "%s× the work of one (2.00: two full cores; about 1.0: one core's two hardware "
             "threads); two threads streaming 6 MiB each had %s× the bandwidth of one; "
             "cache-line round trip %s ns; one thread on the slower CPU ran at %s of its speed "
             "on the faster (1.00: even)." % (
                 results["rounds"], results["repeats"], results["steps"], meta["cpu"],
                 meta["load_average"], meta["date"], " ".join("%.2f" % x for x in ratios),
                 " ".join("%.2f" % x for x in bandwidths), " ".join("n/a" if x is None else "%.0f" % x for x in trips),
                 " ".join("n/a" if x is None else "%.2f" % x for x in evenness))]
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


def replace_between(doc_path, begin, end, text):
    """Replaces what lies between the markers begin and end in doc_path (atomically)."""
    if not os.path.exists(doc_path):
        print("bench: %s not found; table not written there" % doc_path, file=sys.stderr)
        return False
    doc = open(doc_path).read()
    if begin not in doc or end not in doc:
        print("bench: %s has no %s ... %s markers; table not written there" %
              (doc_path, begin, end), file=sys.stderr)
        return False
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    write_atomically(doc_path, head + begin + "\n" + text + "\n" + end + tail)
    return True


def write_atomically(path, text):
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    # mkstemp creates the file readable by its owner only: keep the mode of the file replaced
    # (or the usual one for a new file).
    try:
        mode = os.stat(path).st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    os.chmod(tmp, mode)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True, help="dem-bench executable")
    ap.add_argument("--host-check", help="dem-host-check executable (default: beside --bin)")
    ap.add_argument("--shared", required=True, help="the shared folder (holds bench/*.csv)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=5,
                    help="interleaved rounds of the throughput runs (1 and 2 threads)")
    ap.add_argument("--size-rounds", type=int, default=3,
                    help="rounds of the cost-against-size runs (0: skip them)")
    ap.add_argument("--out", default="bench/results.json")
    ap.add_argument("--doc", "--readme", dest="doc", default="docs/performance.md",
                    help="Markdown file whose table between the bench-table markers is replaced")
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
    checker = args.host_check or os.path.join(os.path.dirname(args.bin), "dem-host-check")
    results["throughput"], results["host_checks"] = interleaved(
        args.bin, checker, packings, args.steps, args.rounds)
    for features, energy in (("full", "on"), ("full", "off"), ("no-rolling", "on"),
                             ("no-dashpots", "on"), ("plain", "on")):
        results["features"].append(
            run_bench(args.bin, packings[1], args.steps, 1, args.repeats, features, energy))
    for skin in SKINS:
        results["skins"].append(
            run_bench(args.bin, packings[1], args.steps, 1, args.repeats, skin=skin))
    if args.size_rounds > 0:
        with tempfile.TemporaryDirectory() as folder:
            results["sizes"] = size_curve(args.bin, packings + [tiled_packing(args.shared, folder)],
                                          args.steps, args.size_rounds)
    write_atomically(args.out, json.dumps(results, indent=2) + "\n")
    text = table(results)
    print(text)
    if replace_between(args.doc, BEGIN, END, text):
        print("bench: table written to %s, figures to %s" % (args.doc, args.out),
              file=sys.stderr)


if __name__ == "__main__":
    main()
