#!/usr/bin/env python3
"""The engine's cost in the states a stage runs through, behind `make bench-states`.

dem-bench --checkpoint times a stage's own scene (walls, material, time step, skin) from a
checkpoint, sheared at constant volume at --rate: the consolidated specimen (before
liquefaction), the specimen at initial liquefaction and the liquefied one flowing at zero
stress, each with one and two threads in interleaved rounds after a host check
(run_suite.py). In the liquefied states few grains touch, so the cost per particle-step
(neighbour list, integration, walls) is the figure to read, not the cost per contact.
Writes bench/states.json and replaces the table between the bench-states markers in
docs/performance.md.
"""
import argparse
import json
import os
import subprocess
import sys

import run_suite

BEGIN = "<!-- bench-states:begin -->"
END = "<!-- bench-states:end -->"


def parse_state(text):
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError("a state is NAME=CHECKPOINT.h5, got %r" % text)
    if not os.path.isfile(path):
        raise argparse.ArgumentTypeError("state %s: no checkpoint %s" % (name, path))
    return name, path


def table(results):
    rows = ["| state | threads | grains | contacts per grain (2C/N) | ns / particle-step | "
            "ns / contact-step | speed-up (rounds) |", "|---|---|---|---|---|---|---|"]
    one = {}
    for r in results["states"]:
        if r["threads"] == 1:
            one[r["state"]] = r
        base = one.get(r["state"], r)
        rounds = [a / b for a, b in zip(base["ns_per_particle_step_per_round"],
                                        r["ns_per_particle_step_per_round"])]
        rows.append("| %s | %d | %d | %.2f | %s | %s | %.2f× (%s) |" % (
            r["state"], r["threads"], r["grains"], 2.0 * r["contacts"] / r["grains"],
            run_suite.fmt(r, "ns_per_particle_step"), run_suite.fmt(r, "ns_per_contact_step"),
            base["ns_per_particle_step"] / r["ns_per_particle_step"],
            " ".join("%.2f" % x for x in rounds)))
    hosts = results["host_checks"]
    rows += ["", "%s: median of %d interleaved rounds of %d steps (min–max), sheared at %g 1/s "
             "at constant volume with the stage's time step and skin, %s, load average %.2f at "
             "the start, %s. Contacts count grain–grain and grain–wall pairs, each once. Host "
             "check before each round: two threads did %s× the work of one; one thread on the "
             "slower CPU ran at %s of its speed on the faster." % (
                 results["experiment"], results["rounds"], results["steps"], results["rate"],
                 results["machine"]["cpu"], results["machine"]["load_average"],
                 results["machine"]["date"],
                 " ".join("%.2f" % h["two_thread_throughput_ratio"] for h in hosts),
                 " ".join("n/a" if h["slower_cpu_relative_speed"] is None
                          else "%.2f" % h["slower_cpu_relative_speed"] for h in hosts))]
    return "\n".join(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True, help="dem-bench executable")
    ap.add_argument("--host-check", help="dem-host-check executable (default: beside --bin)")
    ap.add_argument("--experiment", required=True, help="the experiment the states belong to")
    ap.add_argument("--state", type=parse_state, action="append", required=True,
                    help="NAME=CHECKPOINT.h5, in the order of the table (repeatable)")
    ap.add_argument("--config", help="the experiment file: its cyclic.strain_rate is the rate")
    ap.add_argument("--rate", type=float, help="shear rate (1/s; default: the cyclic stage's)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", default="bench/states.json")
    ap.add_argument("--doc", default="docs/performance.md")
    args = ap.parse_args()
    if args.rate is None:
        if not args.config:
            ap.error("give --rate or --config")
        tool = os.path.join(os.path.dirname(args.bin), "dem-config")
        resolved = json.loads(subprocess.run([tool, "--resolve", args.config], check=True,
                                             capture_output=True, text=True).stdout)
        args.rate = float(resolved["cyclic"]["strain_rate"])
    if args.steps <= 0 or args.rounds <= 0 or not args.rate > 0:
        ap.error("--steps, --rounds and --rate must be positive")
    load = os.getloadavg()[0]
    print("bench-states: load average %.2f at the start (timings need a quiet machine)" % load,
          file=sys.stderr)
    checker = args.host_check or os.path.join(os.path.dirname(args.bin), "dem-host-check")
    paths = [path for _, path in args.state]
    if len(set(paths)) != len(paths):
        ap.error("two states name the same checkpoint")
    name_of = {path: name for name, path in args.state}
    runs, hosts = run_suite.interleaved(args.bin, checker, paths, args.steps, args.rounds,
                                        input_flag="--checkpoint", rate=args.rate)
    states = [dict(r, state=name_of[r["packing"]]) for r in runs]
    for name in name_of.values():
        hashes = {h for r in states if r["state"] == name for h in r["state_hash_per_round"]}
        if len(hashes) != 1:
            sys.exit("bench-states: %s ended in %d different states over the rounds and thread "
                     "counts (1 and 2): the thread count or the run changed a bit" %
                     (name, len(hashes)))
    results = {"experiment": args.experiment, "rate": args.rate, "steps": args.steps,
               "rounds": args.rounds, "states": states, "host_checks": hosts,
               "machine": {"cpu": run_suite.cpu_name(), "load_average": load,
                           "date": subprocess.run(["date", "-u", "+%Y-%m-%d"],
                                                  capture_output=True, text=True).stdout.strip()}}
    run_suite.write_atomically(args.out, json.dumps(results, indent=2) + "\n")
    text = table(results)
    print(text)
    if run_suite.replace_between(args.doc, BEGIN, END, text):
        print("bench-states: table written to %s, figures to %s" % (args.doc, args.out),
              file=sys.stderr)


if __name__ == "__main__":
    main()
