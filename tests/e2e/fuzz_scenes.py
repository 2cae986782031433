#!/usr/bin/env python3
"""Random scenes from the edges of the experiment schema, through generation, consolidation and
shear at the schema's own time step.

Each scene is experiments/tiny.json (200 grains) with random valid materials and numerics set by
--set overrides. It runs dem-specimen, dem-consolidate and dem-shear --monotonic +. A scene
passes when

  - every stage completes with |energy closure| <= the limit (0.02 by default), or
  - a stage refuses it before its first step: a non-zero exit, one line on stderr that names
    the offending setting (a dotted key such as 'material.beta_s'), no output, no diagnostic
    state (a guard trip writes one) and 0 steps in its failure event.

Anything else fails: a guard trip, a crash, a closure past the limit, a partial file. The named
scenes (--named) are the issue's edge cases, each at dt_factor 0.8: frictionless (mu = mu_r = 0,
generated to the densest packing), without rolling resistance (mu_r = 0), the densest packing
(generated frictionless, then Table 1), beta 0.9, k_s/k_n 0.1 and a size ratio of 3.

Usage: fuzz_scenes.py --bin build/bin --config experiments/tiny.json --work DIR
       [--scenes N] [--seed S] [--named [N]] [--jobs J] [--table FILE] [--closure 0.02]
Exit status 0 when every scene passes; the table (Markdown) lists each scene and its outcome.

It resumes: a scene that DIR/results.json holds from the same sources of the stages (the git
trees of engine/, pipeline/ and stages/, with no uncommitted change there) and the same
closure limit is taken from there, not run again. With uncommitted changes every scene runs.
"""
import argparse
import concurrent.futures
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import time

TABLE1 = {"mu": 0.36, "mu_r": 0.25, "beta_n": 0.45, "beta_s": 0.45, "kn": 3.3e4, "ks": 1.65e4}
PAPER_DIAMETERS = [1.4e-4, 1.8e-4, 2.3e-4]  # m
RATIO_3_DIAMETERS = [1.0e-4, 1.7e-4, 3.0e-4]  # m, largest / smallest = 3

# Quicker than tiny's defaults where the scene allows it: a generation at I = 1e-3 to 5 kPa
# takes half a minute on 200 grains; these scenes test stability, not the quasi-static limit.
BASE = {
    "numerics.max_inertial_number": 1e-2,
    "numerics.threads": 1,
    "consolidation.hold_steps": 200,
    "monotonic.max_strain": 0.01,
    # Quasi-static (I < 3e-3) at every density scaling drawn below, so no shear is refused.
    "monotonic.strain_rate": 2.0,
    # A servo that never converges fails within minutes, not the default's hour: 2e7 steps
    # hold the slowest scene seen (beta 0.9, frictionless, densest; more than 3e6 steps).
    "consolidation.max_steps": 20000000,
}


def named_scenes():
    """The issue's edge cases, each at the default step (dt_factor 0.8)."""
    dense = {"specimen.generation_target": "pressure", "specimen.generation_mu": 0.0,
             "specimen.generation_mu_r": 0.0}
    return [
        ("frictionless, densest", dict(dense, **{"material.mu": 0.0, "material.mu_r": 0.0})),
        ("no rolling resistance", {"material.mu_r": 0.0, "specimen.generation_mu_r": 0.0,
                                   "specimen.generation_target": "pressure"}),
        ("densest, then Table 1", dense),
        ("beta 0.9, frictionless, densest",
         dict(dense, **{"material.mu": 0.0, "material.mu_r": 0.0, "material.beta_n": 0.9,
                        "material.beta_s": 0.9})),
        ("k_s/k_n 0.1, beta 0", {"material.ks": 3.3e3, "material.beta_n": 0.0,
                                 "material.beta_s": 0.0}),
        ("size ratio 3, frictionless, densest",
         dict(dense, **{"material.mu": 0.0, "material.mu_r": 0.0,
                        "specimen.diameters": RATIO_3_DIAMETERS,
                        "specimen.wall_pebble_diameter": 1.7e-4})),
    ]


def random_scene(rng):
    """Valid random materials and numerics, weighted towards the schema's edges."""
    def edge(low, high, p_edge=0.25):
        r = rng.random()
        if r < p_edge:
            return low
        if r < 2 * p_edge:
            return high
        return rng.uniform(low, high)

    kn = 10 ** rng.uniform(3.5, 5.5)  # N/m
    mu = 0.0 if rng.random() < 0.3 else rng.uniform(0.0, 1.0)
    mu_r = 0.0 if rng.random() < 0.3 else rng.uniform(0.0, 0.5)
    diameters = rng.choice([PAPER_DIAMETERS, RATIO_3_DIAMETERS])
    weights = [rng.uniform(0.05, 1.0) for _ in range(3)]
    fractions = [w / sum(weights) for w in weights]
    fractions[-1] = 1.0 - sum(fractions[:-1])
    dense = rng.random() < 0.5
    s = {
        "material.kn": kn,
        "material.ks": kn * edge(0.1, 1.0),
        "material.mu": mu,
        "material.mu_r": mu_r,
        "material.beta_n": edge(0.0, 0.9),
        "material.beta_s": edge(0.0, 0.9),
        "material.dashpot_mode": rng.choice([0, 0, 1, 2, 3]),
        "numerics.dt_factor": 0.8 if rng.random() < 0.6 else rng.uniform(0.1, 0.8),
        "numerics.density_scaling": 1.0 if rng.random() < 0.7 else 10 ** rng.uniform(0, 1),
        "numerics.skin_fraction": rng.uniform(0.02, 0.3),
        "numerics.max_inertial_number": 10 ** rng.uniform(-2.5, -2),
        "specimen.diameters": diameters,
        "specimen.mass_fractions": fractions,
        "specimen.wall_pebble_diameter": diameters[1],
        "specimen.walls": rng.random() < 0.8,
        # A void ratio target above the loosest jammed state of the generation friction (a
        # frictional gas jams loose, and dem-specimen then stops with the advice to lower it:
        # mu_gen 0.1 with mu_r,gen 0.1 jammed at e 0.82).
        "specimen.generation_mu": 0.0 if dense else rng.uniform(0.0, 0.05),
        "specimen.generation_mu_r": 0.0,
        "specimen.generation_target": "pressure" if dense else "void_ratio",
        "specimen.void_ratio": rng.uniform(0.75, 0.9),
        "numerics.seed": rng.randrange(1, 10**6),
    }
    return s


def set_args(overrides):
    args = []
    for key, value in sorted(overrides.items()):
        args += ["--set", f"{key}={json.dumps(value)}"]
    return args


SETTING = re.compile(r"\b(material|numerics|specimen|consolidation|reconsolidation|cyclic|"
                     r"branches|monotonic|modulus)\.[a-z_]+")


def run_stage(cmd, out_path, events_path):
    """One stage: (status, detail, closure, seconds)."""
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    seconds = time.monotonic() - start
    diagnostic = out_path + ".diagnostic.h5"
    if proc.returncode < 0:
        return "FAIL", f"killed by signal {-proc.returncode}", None, seconds
    if proc.returncode != 0:
        lines = [l for l in proc.stderr.splitlines() if ": error: " in l]
        message = lines[0] if lines else proc.stderr.strip().splitlines()[-1:]
        partial = [p for p in os.listdir(os.path.dirname(out_path) or ".")
                   if p.startswith(os.path.basename(out_path)) and not p.endswith(".diagnostic.h5")]
        if os.path.exists(diagnostic):
            return "FAIL", f"guard trip: {message}", None, seconds
        steps = last_event(events_path).get("steps")
        if steps != 0:
            return "FAIL", f"stopped after {steps} steps: {message}", None, seconds
        if partial:
            return "FAIL", f"partial output {partial}: {message}", None, seconds
        if len(lines) != 1 or not SETTING.search(lines[0]):
            return "FAIL", f"refusal without one line naming a setting: {proc.stderr.strip()}", \
                None, seconds
        return "refused", lines[0].split(": error: ", 1)[1], None, seconds
    summary = last_event(events_path).get("summary", {})
    return "ok", "", abs(summary.get("energy_closure", float("nan"))), seconds


def last_event(events_path):
    """The last provenance event of a scene's log ({} when there is none)."""
    event = {}
    if os.path.exists(events_path):
        with open(events_path) as f:
            for line in f:
                if line.strip():
                    event = json.loads(line)
    return event


def run_scene(index, name, overrides, args):
    work = os.path.join(args.work, f"scene{index:04d}")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    with open(os.path.join(work, "overrides.json"), "w") as f:
        json.dump(overrides, f, indent=1, sort_keys=True)
    settings = set_args(dict(BASE, **overrides))
    events = os.path.join(work, "events.jsonl")
    common = ["--config", args.config, "--events", events] + settings
    paths = {k: os.path.join(work, f"{k}.h5") for k in ("specimen", "consolidated", "sheared")}
    chain = [
        ("specimen", [os.path.join(args.bin, "dem-specimen"), "--out", paths["specimen"]]),
        ("consolidation", [os.path.join(args.bin, "dem-consolidate"), "--in",
                           paths["specimen"], "--out", paths["consolidated"]]),
        ("shear", [os.path.join(args.bin, "dem-shear"), "--in", paths["consolidated"], "--out",
                   paths["sheared"], "--monotonic", "+"]),
    ]
    result = {"index": index, "name": name, "overrides": overrides, "stages": [],
              "outcome": "ok", "detail": "", "seconds": 0.0, "sources": args.sources,
              "closure_limit": args.closure}
    for (stage, cmd), out in zip(chain, paths.values()):
        status, detail, closure, seconds = run_stage(cmd + common, out, events)
        result["seconds"] += seconds
        result["stages"].append({"stage": stage, "status": status, "closure": closure})
        if status == "ok" and not (closure is not None and closure <= args.closure):
            status, detail = "FAIL", f"{stage}: energy closure {closure} above {args.closure}"
        if status != "ok":
            result["outcome"] = status
            result["detail"] = f"{stage}: {detail}" if status == "refused" else detail
            break
    if result["outcome"] == "ok" and not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return result


def sources_key():
    """The git trees of the stages' sources (engine/, pipeline/, stages/), or None where the
    tree has uncommitted changes there or is no git checkout: the key under which a scene's
    result is reused."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    parts = ["engine", "pipeline", "stages"]
    try:
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--"] + parts,
                               capture_output=True, text=True, check=True).stdout.strip()
        trees = subprocess.run(["git", "-C", root, "rev-parse"] + [f"HEAD:{p}" for p in parts],
                               capture_output=True, text=True, check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        return None
    return None if dirty else "-".join(t[:12] for t in trees)


def reusable_results(args, key):
    """The results of DIR/results.json made from the sources `key` with this closure limit,
    by scene index."""
    path = os.path.join(args.work, "results.json")
    if key is None or not os.path.exists(path):
        return {}
    try:
        with open(path) as f:
            previous = json.load(f)
    except (OSError, ValueError):
        return {}
    return {r["index"]: r for r in previous if isinstance(r, dict) and r.get("sources") == key
            and r.get("closure_limit") == args.closure}


def describe(o):
    m = lambda k, d: o.get(k, d)  # noqa: E731
    kn = m("material.kn", TABLE1["kn"])
    parts = [f"mu {m('material.mu', TABLE1['mu']):.2g}", f"mu_r {m('material.mu_r', TABLE1['mu_r']):.2g}",
             f"beta {m('material.beta_n', 0.45):.2g}/{m('material.beta_s', 0.45):.2g}",
             f"ks/kn {m('material.ks', TABLE1['ks']) / kn:.2g}",
             f"dt_factor {m('numerics.dt_factor', 0.8):.2g}"]
    if m("specimen.diameters", PAPER_DIAMETERS) == RATIO_3_DIAMETERS:
        parts.append("ratio 3")
    if m("specimen.generation_target", "void_ratio") == "pressure":
        parts.append("densest" if m("specimen.generation_mu", 1) == 0 else "pressure")
    return ", ".join(parts)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", required=True, help="folder of the stage executables")
    ap.add_argument("--config", required=True, help="the base experiment (experiments/tiny.json)")
    ap.add_argument("--work", required=True, help="scratch folder (one sub-folder per scene)")
    ap.add_argument("--scenes", type=int, default=0, help="random scenes (count)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the scene generator")
    ap.add_argument("--named", type=int, nargs="?", const=len(named_scenes()), default=0,
                    help="also run the first N named edge scenes (all without N)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="scenes at once")
    ap.add_argument("--closure", type=float, default=0.02,
                    help="largest |energy closure| of a completed stage (dimensionless)")
    ap.add_argument("--table", help="write the Markdown table here")
    ap.add_argument("--keep", action="store_true", help="keep the folders of passing scenes")
    args = ap.parse_args()
    if args.scenes < 0 or args.jobs < 1 or not (args.closure > 0):
        ap.error("--scenes >= 0, --jobs >= 1 and --closure > 0 are required")
    for exe in ("dem-specimen", "dem-consolidate", "dem-shear"):
        if not os.access(os.path.join(args.bin, exe), os.X_OK):
            ap.error(f"{os.path.join(args.bin, exe)} is not an executable (build first)")
    os.makedirs(args.work, exist_ok=True)
    rng = random.Random(args.seed)
    scenes = named_scenes()[:args.named]
    scenes += [(f"random {k + 1}", random_scene(rng)) for k in range(args.scenes)]
    if not scenes:
        ap.error("nothing to run: give --named or --scenes N")
    args.sources = sources_key()
    previous = reusable_results(args, args.sources)
    results = [previous[i] for i, (n, o) in enumerate(scenes)
               if i in previous and previous[i]["name"] == n and previous[i]["overrides"] == o]
    done = {r["index"] for r in results}
    if results:
        print(f"[fuzz-scenes] {len(results)} scenes taken from {args.work}/results.json "
              f"(sources {args.sources})", flush=True)
    counts = write_outputs(results, len(scenes), args)
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(run_scene, i, n, o, args) for i, (n, o) in enumerate(scenes)
                   if i not in done]
        for fut in concurrent.futures.as_completed(futures):
            r = fut.result()
            results.append(r)
            closures = [s["closure"] for s in r["stages"] if s["closure"] is not None]
            print(f"[fuzz-scenes] {len(results)}/{len(scenes)} scene {r['index']} ({r['name']}): "
                  f"{r['outcome']}{' ' + r['detail'] if r['detail'] else ''}; max closure "
                  f"{max(closures) if closures else float('nan'):.2g}, {r['seconds']:.0f} s",
                  flush=True)
            # The table so far after every scene: a run stopped early keeps what it found.
            counts = write_outputs(results, len(scenes), args)
    print(f"[fuzz-scenes] {counts['summary']}")
    return 1 if counts["FAIL"] else 0


def write_outputs(results, planned, args):
    """The Markdown table (--table) and results.json of the scenes done; returns the counts."""
    results = sorted(results, key=lambda r: r["index"])
    counts = {k: sum(r["outcome"] == k for r in results) for k in ("ok", "refused", "FAIL")}
    closures = [s["closure"] for r in results for s in r["stages"] if s["closure"] is not None]
    done = "" if len(results) == planned else f" of {planned} planned"
    lines = [f"{len(results)} scenes{done} (generator seed {args.seed}): {counts['ok']} completed, "
             f"{counts['refused']} refused before their first step, {counts['FAIL']} failed; "
             f"largest |energy closure| of a completed stage {max(closures) if closures else 0:.3g} "
             f"(limit {args.closure}).", "",
             "| scene | settings | outcome | max closure per stage | s |", "|---|---|---|---|---|"]
    for r in results:
        per_stage = " / ".join(f"{s['closure']:.1e}" if s["closure"] is not None else s["status"]
                               for s in r["stages"])
        outcome = r["outcome"] + (f": {r['detail']}" if r["detail"] else "")
        lines.append(f"| {r['name']} | {describe(r['overrides'])} | {outcome} | {per_stage} | "
                     f"{r['seconds']:.0f} |")
    text = "\n".join(lines) + "\n"
    if args.table:
        tmp = args.table + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, args.table)
    tmp = os.path.join(args.work, "results.json.tmp")
    with open(tmp, "w") as f:
        json.dump(results, f, indent=1)
    os.replace(tmp, os.path.join(args.work, "results.json"))
    counts["summary"] = lines[0]
    return counts


if __name__ == "__main__":
    sys.exit(main())
