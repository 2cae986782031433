#!/usr/bin/env python3
"""Publish the outcome of an experiment run, not its checkpoints (`make reproduction`).

From runs/<exp>/ (after `make <exp>`, which leaves the tables, the figures and report.md) it
writes into --out (docs/reproduction/ for the paper run):
  report.md          the run's report, its figure links pointing at figures/
  figures/           Figures 3-9 as PNG (the PDFs stay in the run folder)
  series/<state>.csv each checkpoint's own sampled series (its last segment of the dem-series
                     table; the ancestors' rows are in their own files), the data behind
                     Figures 3-8
  fabric/<state>.csv the contact-normal roses (dem-fabric), the data behind Figure 9
  events.jsonl       the provenance event that wrote each checkpoint, complete (configuration,
                     executable, engine version, hashes, wall time), oldest first
  hashes.txt         state hash of every checkpoint, for `dem-provenance verify` and for
                     comparing a re-run bit for bit
  stages.csv         stage, steps, wall time (s) and threads of every checkpoint's stage
  seeds.md           the anisotropy per specimen seed and its noise floor (make seeds), if any
  rate-check/, liquefaction-check/, diagnostics/
                     the side checks' event records (and the rate check's comparison, its
                     half- and quarter-rate series, the rate ladders' tables, the dashpot
                     diagnostics' table, the other stage kinds' rates in rate-check/stages/),
                     where the run has them
The output folder is replaced as a whole (written beside it, then renamed), so a failure
never leaves a half-published result. Entries of the old folder that this script does not
write (OWN below: other publications placed beside it, such as calibration/ or archive/)
are carried over unchanged.
"""
import argparse
import csv
import json
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import tables as tb  # noqa: E402


# What a publication consists of; everything else in --out belongs to someone else.
OWN = {"report.md", "figures", "series", "fabric", "events.jsonl", "hashes.txt", "stages.csv",
       "seeds.md", "rate-check", "liquefaction-check", "diagnostics"}


# stages.csv: one row per checkpoint, from the last event of its lineage (the stage that wrote
# it) and the rows of its own series segment.
STAGE_COLUMNS = ["checkpoint", "stage", "steps", "wall_s", "threads", "start_utc", "end_utc",
                 "series_rows"]


def stage_row(checkpoint, lineage, series_rows):
    """A stages.csv row (STAGE_COLUMNS) of one checkpoint from its lineage document."""
    event = ((lineage or {}).get("events") or [{}])[-1]
    return [checkpoint, event.get("stage"), event.get("steps"), event.get("wall_s"),
            event.get("threads"), event.get("start_utc"), event.get("end_utc"), series_rows]


def carry_over_others(out, staging):
    """Copies the entries of the old publication folder that are not OWN into the new one."""
    for name in sorted(os.listdir(out)):
        if name in OWN:
            continue
        source = os.path.join(out, name)
        if os.path.isdir(source):
            shutil.copytree(source, os.path.join(staging, name), symlinks=True)
        else:
            shutil.copy2(source, os.path.join(staging, name))


def fail(message):
    print(f"publish_reproduction.py: error: {message}", file=sys.stderr)
    sys.exit(1)


def own_segment_rows(source):
    """(header, the rows of the last segment) of a dem-series table, plain or .gz."""
    with tb.open_text(source) as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    return header, [r for r in rows if r[1] == rows[-1][1]] if rows else []


def own_segment(source, target):
    """Copy the rows of the last segment of a dem-series table."""
    header, own = own_segment_rows(source)
    if not own:
        return 0
    with open(target, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(own)
    return len(own)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", required=True, help="run folder, e.g. runs/paper")
    ap.add_argument("--out", required=True, help="folder to (re)write, e.g. docs/reproduction")
    args = ap.parse_args()
    run = args.run.rstrip("/")
    tables = os.path.join(run, "tables")
    figures = os.path.join(run, "figures")
    report = os.path.join(run, "report.md")
    for path in (tables, figures, report):
        if not os.path.exists(path):
            fail(f"{path} is missing: run `make figures EXP=<exp>` (or the experiment) first")

    states = sorted(f[: -len(".inspect.json")] for f in os.listdir(tables)
                    if f.endswith(".inspect.json"))
    if not states:
        fail(f"no checkpoint tables in {tables}")
    inspect = {s: json.load(open(os.path.join(tables, s + ".inspect.json"))) for s in states}
    lineage = {}
    for s in states:
        path = os.path.join(tables, s + ".lineage.json")
        lineage[s] = json.load(open(path)) if os.path.exists(path) else {}

    out = os.path.abspath(args.out)
    parent = os.path.dirname(out)
    os.makedirs(parent, exist_ok=True)
    staging = tempfile.mkdtemp(prefix=".publish-", dir=parent)
    try:
        for sub in ("figures", "series", "fabric"):
            os.makedirs(os.path.join(staging, sub))
        pngs = sorted(f for f in os.listdir(figures) if f.endswith(".png"))
        for f in pngs:
            shutil.copy2(os.path.join(figures, f), os.path.join(staging, "figures", f))
        text = open(report).read()
        relative = os.path.relpath(figures, os.path.dirname(os.path.abspath(report)))
        text = text.replace(f"]({relative}/", "](figures/").replace(".pdf)", ".png)")
        with open(os.path.join(staging, "report.md"), "w") as f:
            f.write(text)

        rows = {}
        for s in states:
            series = os.path.join(tables, s + ".series.csv")
            if os.path.exists(series):
                rows[s] = own_segment(series, os.path.join(staging, "series", s + ".csv"))
            fabric = os.path.join(tables, s + ".fabric.csv")
            if os.path.exists(fabric):
                shutil.copy2(fabric, os.path.join(staging, "fabric", s + ".csv"))

        hashes = {s: inspect[s].get("state_hash") for s in states}
        with open(os.path.join(staging, "hashes.txt"), "w") as f:
            f.write("# checkpoint  state hash (SHA-256 of the state, dem-inspect --json)\n")
            for s in states:
                f.write(f"{s}.h5  {hashes[s]}\n")

        # The complete event of each checkpoint's own stage, from the run's event log.
        wanted = {h: s for s, h in hashes.items() if h}
        found = {}
        events_log = os.path.join(run, "events.jsonl")
        if os.path.exists(events_log):
            for line in open(events_log):
                try:
                    event = json.loads(line)
                except json.JSONDecodeError:
                    continue
                h = event.get("output_state_hash")
                if h in wanted and event.get("status") == "ok":
                    found[wanted[h]] = event
        with open(os.path.join(staging, "events.jsonl"), "w") as f:
            for s in sorted(found, key=lambda s: found[s].get("start_utc", "")):
                f.write(json.dumps(found[s], sort_keys=True) + "\n")

        with open(os.path.join(staging, "stages.csv"), "w", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(STAGE_COLUMNS)
            for s in states:
                writer.writerow(stage_row(s, lineage[s], rows.get(s, 0)))

        # The side checks beside the DAG (make rate-check, make liquefaction-check): their
        # event records, the rate check's comparison and the half-rate stage's own series, so
        # their numbers in the report can be checked too.
        ladders = [(folder, ("events.jsonl", "ladder.md", "ladder.csv"))
                   for folder in tb.ladder_folders(run)]
        for check, files in ([("rate-check", ("events.jsonl", "rate_check.md"))] + ladders +
                             [(os.path.join("rate-check", "stages"),
                               ("events.jsonl", "stage_rates.md", "stage_rates.csv")),
                              ("liquefaction-check", ("events.jsonl",)),
                              ("diagnostics", ("events.jsonl", "diagnostics.md"))]):
            for name in files:
                source = os.path.join(run, check, name)
                if os.path.exists(source):
                    os.makedirs(os.path.join(staging, check), exist_ok=True)
                    shutil.copy2(source, os.path.join(staging, check, name))
        seeds = run + "-seeds.md"  # make seeds EXP=<exp> ... writes it beside the run folder
        if os.path.exists(seeds):
            shutil.copy2(seeds, os.path.join(staging, "seeds.md"))
        for series, published in (("halved", "a_half_rate"), ("quartered", "a_quarter_rate")):
            source = os.path.join(run, "rate-check", series + ".series.csv")
            if os.path.exists(source):
                own_segment(source, os.path.join(staging, "rate-check", published + ".csv"))

        missing_events = sorted(set(states) - set(found))
        if os.path.isdir(out):
            carry_over_others(out, staging)
            old = out + ".old"
            shutil.rmtree(old, ignore_errors=True)
            os.rename(out, old)
            os.rename(staging, out)
            shutil.rmtree(old)
        else:
            os.rename(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    print(f"publish_reproduction.py: {len(states)} checkpoints, {len(pngs)} figures -> {out}")
    if missing_events:
        print("publish_reproduction.py: note: no event record in events.jsonl for " +
              ", ".join(missing_events), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
