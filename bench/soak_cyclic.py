#!/usr/bin/env python3
"""Long soak of the cyclic stage (issue 6): the experiment's cyclic stage run for many cycles.

Starts dem-cyclic on a consolidated checkpoint with cyclic.cycles overridden, samples the
process's resident memory (VmRSS, from /proc) once a second while it runs, then reads the
stage's series back with dem-series and checks three things:
  * the stage exits 0: no stability guard tripped, every cycle completed;
  * the energy balance never drifts beyond numerics.energy_closure_warning (the closure error
    of every sample, relative to the stage's first sample, as the stage itself reports it);
  * memory stays flat: the resident size over the last quarter of the run exceeds the one at
    the end of the first quarter by at most --memory-tolerance (relative) + 1 MiB, beyond the
    sampled series the stage holds until it writes its checkpoint (8 bytes per value; the
    samples of the last three quarters of the run).
Writes <out>/soak.json (the verdict and the figures) and <out>/memory.csv; exits 1 on a failed
check. Not part of CI: 50 cycles of the quick experiment take minutes.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time


def rss_bytes(pid):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def read_series(tool, checkpoint):
    """The cyclic stage's rows and the last event's summary."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "series.csv")
        subprocess.run([tool, checkpoint, "--csv", path, "--json", path + ".json"], check=True,
                       stdout=subprocess.DEVNULL)
        with open(path) as f:
            rows = list(csv.DictReader(f))
        with open(path + ".json") as f:
            events = json.load(f)["events"]
    return [r for r in rows if r["stage"] == "cyclic"], events[-1].get("summary", {})


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--bin", default="build/bin", help="folder of the stage binaries")
    ap.add_argument("--exp", default="experiments/quick.json", help="experiment file")
    ap.add_argument("--in", dest="input", required=True, help="consolidated checkpoint (HDF5)")
    ap.add_argument("--out", default="runs/soak", help="folder for the soak's files")
    ap.add_argument("--cycles", type=int, default=50)
    ap.add_argument("--memory-tolerance", type=float, default=0.05,
                    help="allowed relative growth of resident memory (default 0.05)")
    ap.add_argument("--set", action="append", default=[], help="extra dotted.key=JSON override")
    args = ap.parse_args()

    # The limit as the stage applies it: the schema's default where the file sets none.
    resolved = subprocess.run([os.path.join(args.bin, "dem-config"), "--resolve", args.exp],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if resolved.returncode != 0:
        sys.exit(f"soak_cyclic: {args.exp}: {resolved.stderr.strip()}")
    closure_limit = json.loads(resolved.stdout)["numerics"]["energy_closure_warning"]
    os.makedirs(args.out, exist_ok=True)
    out = os.path.join(args.out, "soak.h5")
    if os.path.exists(out):
        os.remove(out)
    cmd = [os.path.join(args.bin, "dem-cyclic"), "--config", args.exp, "--in", args.input,
           "--out", out, "--set", "cyclic.cycles=%d" % args.cycles,
           "--set", "cyclic.stop_at_liquefaction=false"]
    for s in args.set:
        cmd += ["--set", s]
    print(" ".join(cmd), flush=True)
    start = time.monotonic()
    proc = subprocess.Popen(cmd)
    samples = []
    while proc.poll() is None:
        rss = rss_bytes(proc.pid)
        if rss is not None:
            samples.append((time.monotonic() - start, rss))
        time.sleep(1.0)
    wall = time.monotonic() - start
    code = proc.returncode

    with open(os.path.join(args.out, "memory.csv"), "w") as f:
        f.write("wall_s,rss_bytes\n")
        for t, r in samples:
            f.write("%.1f,%d\n" % (t, r))

    verdict = {"command": cmd, "exit_code": code, "wall_s": round(wall, 1),
               "energy_closure_limit": closure_limit, "memory_tolerance": args.memory_tolerance}
    failures = []
    if code != 0:
        failures.append("dem-cyclic exited %d (a guard trip or an error: see its output and %s)"
                        % (code, out + ".diagnostic.h5"))
    else:
        rows, summary = read_series(os.path.join(args.bin, "dem-series"), out)
        closure = [float(r["energy_closure"]) for r in rows]
        strain = [float(r["strain_zx"]) for r in rows]
        p = [float(r["p"]) for r in rows]
        worst = max(range(len(closure)), key=lambda i: abs(closure[i]))
        verdict.update({
            "samples": len(rows), "steps": int(float(rows[-1]["step"])),
            "series_bytes": 8 * len(rows) * (len(rows[0]) - 2),
            "max_abs_energy_closure": abs(closure[worst]),
            "energy_closure_at_max_step": int(float(rows[worst]["step"])),
            "final_energy_closure": closure[-1],
            "strain_range": [min(strain), max(strain)],
            "p_min_Pa": min(p), "p_end_Pa": p[-1],
            "cycles": summary.get("cycles"),
            "half_cycles_to_initial_liquefaction":
                summary.get("half_cycles_to_initial_liquefaction"),
            "strain_limited_half_cycles": summary.get("strain_limited_half_cycles"),
        })
        if summary.get("cycles") != args.cycles:
            failures.append("completed %s cycles, not %d" % (summary.get("cycles"), args.cycles))
        if abs(closure[worst]) > closure_limit:
            failures.append("energy closure %.3g at step %s exceeds %.3g"
                            % (closure[worst], rows[worst]["step"], closure_limit))
    if len(samples) >= 8:
        quarter = len(samples) // 4
        early = max(r for _, r in samples[quarter - 1:quarter + 1])
        late = max(r for _, r in samples[-quarter:])
        verdict.update({"rss_early_bytes": early, "rss_late_bytes": late,
                        "rss_peak_bytes": max(r for _, r in samples),
                        "rss_growth": late / early - 1})
        series_growth = verdict.get("series_bytes", 0) * 3 // 4
        verdict["series_growth_bytes"] = series_growth
        if late > early * (1 + args.memory_tolerance) + series_growth + 2**20:
            failures.append("resident memory grew from %.1f MiB to %.1f MiB, beyond the series' "
                            "%.1f MiB" % (early / 2**20, late / 2**20, series_growth / 2**20))
    else:
        verdict["rss_note"] = "run too short to judge memory (%d samples)" % len(samples)
    verdict["failures"] = failures
    verdict["passed"] = not failures
    with open(os.path.join(args.out, "soak.json"), "w") as f:
        json.dump(verdict, f, indent=2)
    print(json.dumps(verdict, indent=2))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
