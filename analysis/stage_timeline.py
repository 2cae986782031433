#!/usr/bin/python3
"""How a run used the machine: span, critical path and idle core-seconds of its stages.

    stage_timeline.py EVENTS.jsonl [EVENTS.jsonl ...] [--cores N]

EVENTS.jsonl is a run's event log (runs/<name>/events.jsonl) or a published one
(docs/reproduction/events.jsonl). Several logs are one schedule: an ensemble's seeds, each in
its own run folder (make ensemble-timeline), their stages named <folder>/<checkpoint>. For each
checkpoint the last successful event counts; a stage's parent is the stage that wrote its --in.

  span                 first stage start to last stage end (s)
  stage time           sum of the stages' wall times (s)
  core-seconds used    sum over stages of threads x seconds (wall_s_by_threads where a stage
                       shared the cores, else threads x wall_s)
  idle core-seconds    cores x span - core-seconds used
  critical path        the chain of checkpoints (each stage's --in is its parent's --out)
                       with the largest sum of wall times: no schedule on any number of
                       cores ends sooner than its length

Standard library only.
"""
import argparse
import datetime
import json
import os
import sys


def utc(text):
    return datetime.datetime.strptime(text, "%Y-%m-%dT%H:%M:%SZ").replace(
        tzinfo=datetime.timezone.utc).timestamp()


def load(path):
    """{output path: the last successful event that wrote it}."""
    stages = {}
    with open(path) as f:
        for number, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                event = json.loads(line)
            except json.JSONDecodeError as e:
                sys.exit(f"stage_timeline.py: {path}:{number}: not JSON ({e})")
            if event.get("status") != "ok":
                continue
            stages[os.path.normpath(event.get("output", ""))] = event
    if not stages:
        sys.exit(f"stage_timeline.py: {path} holds no successful stage event")
    return stages


def display_names(stages, several):
    """A stage's checkpoint name, with its run folder's where several logs are read."""
    def name(path):
        stem = os.path.splitext(os.path.basename(path))[0]
        return os.path.join(os.path.basename(os.path.dirname(path)), stem) if several else stem
    return {path: name(path) for path in stages}


def core_seconds(event):
    by_threads = event.get("wall_s_by_threads")
    if by_threads:
        return sum(int(t) * s for t, s in by_threads.items())
    return (event.get("threads") or 1) * event["wall_s"]


def critical_path(stages):
    """(length in s, [output paths]) of the chain with the largest sum of wall times."""
    parent = {path: os.path.normpath(e["input"]) if e.get("input") else None
              for path, e in stages.items()}
    best = {}

    def length(path):
        if path not in best:
            up = parent.get(path)
            before = length(up) if up in stages else (0.0, [])
            best[path] = (before[0] + stages[path]["wall_s"], before[1] + [path])
        return best[path]

    return max((length(p) for p in stages), key=lambda p: p[0])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("events", nargs="+", help="event logs (events.jsonl), one schedule")
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 1,
                        help="cores of the machine the run had (default: this machine's)")
    args = parser.parse_args()
    stages = {}
    for path in args.events:
        stages.update(load(path))
    names = display_names(stages, len(args.events) > 1)
    start = min(utc(e["start_utc"]) for e in stages.values())
    end = max(utc(e["end_utc"]) for e in stages.values())
    span = end - start
    used = sum(core_seconds(e) for e in stages.values())
    stage_time = sum(e["wall_s"] for e in stages.values())
    length, chain = critical_path(stages)
    print(f"stages: {len(stages)}")
    print(f"span: {span:.0f} s (first start to last end)")
    print(f"stage time: {stage_time:.0f} s")
    print(f"core-seconds used: {used:.0f} of {args.cores} x {span:.0f} = {args.cores * span:.0f}")
    print(f"idle core-seconds: {args.cores * span - used:.0f}")
    print(f"critical path: {length:.0f} s: " +
          " -> ".join(f"{names[p]} ({stages[p]['wall_s']:.0f} s)" for p in chain))


if __name__ == "__main__":
    main()
