#!/usr/bin/env python3
"""Every study as make rules: the one generator behind make sweep, calibrate, rate-check,
rate-ladder, recovery-check, liquefaction-check, modulus-curve and seeds.

A study is a JSON file of one of two forms.

A sweep (experiments/sweeps/) runs a chain of stages from nothing for every combination of its
values, and a stage whose inputs are the same for several branches runs once for all of them:
    {
      "experiment": "paper",                  base experiment, experiments/<name>.json
      "description": "...",                   one line for the summary (optional)
      "grid": {"specimen.generation_mu": [0.2, 0.36], "specimen.friction_onset_void_ratio": [0.75]},
      "points": [{"specimen.generation_mu": 0.25}],   single branches besides the grid (optional)
      "set": {"cyclic.cycles": 10},           overrides of every branch (optional)
      "stages": ["specimen", "consolidated", "a"],   the chain each branch runs (optional)
      "choose": {...},                        acceptance criteria of a calibration (optional)
      "figure": "liquefaction_curve"          a figure besides the summary's (optional)
    }
Its runs go to RUNS/<stem>/ (RUNS/<stem>-<NAME>/ with --experiment NAME). Each stage's
checkpoint lives in a folder named by the overrides that reach it (experiment_stamps.py
GROUPS), so branches that differ only in a later stage share the earlier checkpoints; a
folder's `<stage>.overrides.json` stamp holds what its stage depends on and is rewritten only
when that changes. The rules go to RUNS/<name>/sweep.mk (target sweep-targets).

A side study (experiments/studies/) runs named points, each one stage from a checkpoint of an
experiment's run folder or from another point, into one folder:
    {
      "description": "...",
      "from": "$start",                       the run folder's checkpoint every point starts from
      "needs": ["a"],                         more run-folder checkpoints its analysis reads
      "folder": "rate-check/ladder-{start}",  under RUNS/<experiment>/ ("{experiment}-x": RUNS/)
      "variables": {"rates": {"default": [10, 5], "order": "descending"},   set by --var
                    "start": {"default": "consolidated"},          a string variable
                    "sense": {"default": "pos", "choices": ["pos", "neg"]}},
      "stage": {"run": "monotonic", "direction": "$sense"},   cyclic | monotonic | travel |
                                              to-strain | consolidation | reconsolidation |
                                              experiment
      "set": {"numerics.threads": 1},         overrides of every point; "$rates" is a variable
      "points": [{"name": "mono_{rate}", "each": {"rate": "$rates"},
                  "set": {"monotonic.strain_rate": "$rate"},
                  "scale": {"numerics.dt_factor": 1.05},      times the experiment's value
                  "from": "@other_point"}],   or {"expand": "modulus.strain_amplitudes"}
      "targets_order": "reversed"             make -j starts the last point first
    }
Its rules go to <folder>/study.mk (target study-targets): one target per point with a stamp
`<point>.overrides.json` of what it depends on, events in <folder>/events.jsonl. A "travel"
stage is dem-shear --travel G, a "to-strain" stage ({"run": "to-strain", "strain": G}) a
branch's dem-shear --to-strain G, "consolidation" and "reconsolidation" dem-consolidate with
that section; an "experiment" point is a whole DAG of the experiment with
numerics.seed set (make seeds, make ensemble; its "scope" all, cons or findings, and with
"rate_kind", "rate_factor" and "reuse" one stage kind's rate scaled from the seed's finished
folder, make ensemble-rate-check: experiment_rule, rate_kinds.py).

Either way make -j runs points side by side, a finished point is never run again, an
interrupted study resumes, and with make's LAUNCH=slurm every stage runs as a Slurm job
(launch-stage), named after its folder and checkpoint. The tables are written by analysis/,
which only reads (analysis/sweep_summary.py for sweeps).

    study.py makefile STUDY --runs RUNS --bin BIN --experiments DIR [--experiment NAME]
                            [--run FOLDER] [--var NAME=VALUE ...]   writes the rules, prints their path
    study.py needs STUDY ...                                        the checkpoints a side study reads
Standard library only; side studies call BIN/dem-config --resolve for the experiment's values.
"""
import argparse
import hashlib
import itertools
import json
import os
import shlex
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from experiment_stamps import GROUPS, write_if_changed  # noqa: E402
import rate_kinds  # noqa: E402
import stage_declarations  # noqa: E402

# The chain of stages a sweep can run: checkpoint name, stamp group, executable and arguments.
STAGES = {
    "specimen": ("specimen", "dem-specimen", []),
    "consolidated": ("consolidation", "dem-consolidate", ["--section", "consolidation"]),
    "a": ("cyclic", "dem-cyclic", []),
}
CHAIN = list(STAGES)


class SweepError(Exception):
    pass


# Figures a sweep file can ask for besides the summary's, drawn from its summary table.
FIGURES = {"liquefaction_curve"}
REPOSITORY = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))


def load_sweep(path, experiment=None):
    try:
        with open(path, encoding="utf-8") as f:
            sweep = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SweepError(f"{path}: {e}")
    if not isinstance(sweep, dict):
        raise SweepError(f"{path}: expected a JSON object")
    known = {"experiment", "description", "grid", "points", "set", "stages", "choose", "figure"}
    unknown = sorted(set(sweep) - known)
    if unknown:
        raise SweepError(f"{path}: unknown key(s) {', '.join(unknown)}")
    if not isinstance(sweep.get("experiment"), str):
        raise SweepError(f"{path}: 'experiment' must name an experiment (text)")
    grid = sweep.get("grid", {})
    listed = sweep.get("points", [])
    if not isinstance(grid, dict) or not isinstance(listed, list) or not (grid or listed):
        raise SweepError(f"{path}: 'grid' must map dotted keys to lists of values, or 'points' "
                         "list objects of dotted keys")
    for key, values in grid.items():
        check_key(path, "grid", key)
        if not isinstance(values, list) or not values:
            raise SweepError(f"{path}: grid key '{key}' needs a non-empty list of values")
    for point in listed:
        if not isinstance(point, dict) or not point:
            raise SweepError(f"{path}: every entry of 'points' must be an object of dotted keys")
        for key in point:
            check_key(path, "points", key)
    fixed = sweep.get("set", {})
    if not isinstance(fixed, dict):
        raise SweepError(f"{path}: 'set' must map dotted keys to values")
    stages = sweep.get("stages", CHAIN)
    if stages != CHAIN[: len(stages)] or not stages:
        raise SweepError(f"{path}: 'stages' must be a start of {CHAIN}")
    sweep["stages"] = stages
    sweep["set"] = fixed
    sweep["name"] = os.path.splitext(os.path.basename(path))[0]
    if experiment is not None:
        sweep["experiment"] = experiment
        sweep["name"] += "-" + experiment
    figure = sweep.get("figure")
    if figure is not None:
        if figure not in FIGURES:
            raise SweepError(f"{path}: 'figure' must be one of {', '.join(sorted(FIGURES))}")
        if "cyclic.csr" not in point_keys(sweep) or "a" not in stages:
            raise SweepError(f"{path}: the figure '{figure}' needs cyclic.csr among the varied "
                             "keys and the cyclic stage 'a' in 'stages'")
    return sweep


def check_key(path, where, key):
    if "." not in key or key.split(".")[0] not in sections_read():
        raise SweepError(f"{path}: {where} key '{key}' is not a dotted key of a section")


def sections_read():
    return {section for group in GROUPS.values() for section in group}


def points(sweep):
    """The listed points, then every combination of the grid, each as an ordered list of
    (key, value) overrides."""
    grid = sweep.get("grid", {})
    keys = list(grid)
    combinations = [list(zip(keys, values))
                    for values in itertools.product(*(grid[k] for k in keys))] if grid else []
    return [list(point.items()) for point in sweep.get("points", [])] + combinations


def point_keys(sweep):
    """The dotted keys that vary, in the order they first appear."""
    keys = []
    for point in points(sweep):
        keys += [k for k, _ in point if k not in keys]
    return keys


def value_text(value):
    return json.dumps(value, separators=(",", ":"))


def slug(overrides):
    """Folder name of a set of overrides: readable, and safe as a path and in make."""
    if not overrides:
        return ""
    parts = []
    for key, value in overrides:
        text = value_text(value).replace('"', "")
        # No '=', ':' or ',' in the name: make would read those as assignments or lists.
        parts.append(key.split(".")[-1] + "_" + "".join(c if c.isalnum() or c in "-.+" else "_"
                                                          for c in text))
    name = "__".join(parts)
    if len(name) > 120:
        name = name[:80] + "-" + hashlib.sha256(name.encode()).hexdigest()[:12]
    return name


def stage_plan(sweep, point):
    """For one point: per stage of the chain, its folder (relative to the sweep's), the
    overrides it runs with and the ones its folder is named by."""
    overrides = list(sweep["set"].items()) + point
    plan = []
    folder = ""
    read_before = set()
    for stage in sweep["stages"]:
        group = STAGES[stage][0]
        reads = set(GROUPS[group])
        # The grid keys of sections no earlier stage read name this stage's level of folders.
        own = [(k, v) for k, v in point if k.split(".")[0] in reads - read_before]
        if own:
            folder = os.path.join(folder, slug(own)) if folder else slug(own)
        relevant = [(k, v) for k, v in overrides if k.split(".")[0] in reads]
        plan.append({"stage": stage, "folder": folder, "overrides": relevant, "group": group})
        read_before |= reads
    return plan


def stage_folder(root, step):
    """The folder of one stage of stage_plan() under the sweep's folder `root`."""
    return os.path.join(root, step["folder"]) if step["folder"] else root


def make_command(words):
    """A command line for a make recipe: shell-quoted, with make's '$' doubled."""
    return " ".join(shlex.quote(w).replace("$", "$$") for w in words)


def write_makefile(sweep, runs, bin_dir, experiments):
    name = sweep["name"]
    root = os.path.join(runs, name)
    config = os.path.join(experiments, sweep["experiment"] + ".json")
    try:
        with open(config, encoding="utf-8") as f:
            base = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SweepError(f"{config}: {e}")
    rules = {}
    finals = []
    for point in points(sweep):
        previous = None
        for step in stage_plan(sweep, point):
            folder = stage_folder(root, step)
            target = os.path.join(folder, step["stage"] + ".h5")
            if target not in rules:
                stamp = os.path.join(folder, step["stage"] + ".overrides.json")
                stamp_content = {
                    "sections": {s: base.get(s) for s in GROUPS[step["group"]]},
                    "overrides": {k: v for k, v in step["overrides"]},
                }
                os.makedirs(folder, exist_ok=True)
                write_if_changed(stamp, json.dumps(stamp_content, indent=2, sort_keys=True) + "\n")
                executable = STAGES[step["stage"]][1]
                command = [os.path.join(bin_dir, executable), "--config", config]
                for key, value in step["overrides"]:
                    command += ["--set", f"{key}={value_text(value)}"]
                if previous:
                    command += ["--in", previous]
                command += ["--out", target] + STAGES[step["stage"]][2]
                prerequisites = [stamp, os.path.join(bin_dir, executable)]
                if previous:
                    prerequisites.insert(0, previous)
                rules[target] = (prerequisites, "$(LAUNCH_STAGE)" + make_command(command))
            previous = target
        finals.append(previous)
    launcher = os.path.join(os.path.dirname(os.path.abspath(__file__)), "launch-stage")
    lines = [f"# Generated by pipeline/make/study.py from the sweep '{name}'; do not edit.",
             f"SWEEP_TARGETS := {' '.join(finals)}",
             "# LAUNCH=slurm runs every stage as a Slurm job named <sweep>/<folder>/<checkpoint>",
             "# (pipeline/make/launch-stage); LAUNCH=local runs the stage command itself.",
             "LAUNCH ?= local",
             f"SWEEP_ROOT := {root}",
             "LAUNCH_STAGE = $(if $(filter slurm,$(LAUNCH))," + make_command([launcher])
             + f" --job-name {name}/$(patsubst $(SWEEP_ROOT)/%,%,$(basename $@)) -- )",
             "", ".PHONY: sweep-targets", "sweep-targets: $(SWEEP_TARGETS)", ""]
    for target, (prerequisites, command) in rules.items():
        lines += [f"{target}: {' '.join(prerequisites)}", f"\t{command}", ""]
    os.makedirs(root, exist_ok=True)
    write_if_changed(os.path.join(root, "sweep.mk"), "\n".join(lines))
    return os.path.join(root, "sweep.mk")



# ---------------------------------------------------------------------------------------------
# Side studies: points that each run one stage from a checkpoint of an experiment's run folder
# (or from another point), into one folder, with per-point overrides and stage arguments.

# A side study's stage kinds: executable, stamp group (the stages' declarations), arguments
# (from the stage object); "experiment" runs a whole DAG.
STAGE_KINDS = {**stage_declarations.study_kinds(), "experiment": (None, None)}
STUDY_KEYS = {"description", "experiment", "from", "needs", "folder", "variables", "stage",
              "set", "points", "targets_order"}
POINT_KEYS = {"name", "each", "set", "scale", "from", "stage", "expand"}


def is_side_study(raw):
    return isinstance(raw, dict) and ("folder" in raw or "stage" in raw)


def parse_variable(name, declared, text):
    """A command-line value for a declared variable: a list of numbers where the default is a
    list ("10 5 2" or "10,5,2"), else one number."""
    default = declared.get("default")
    if isinstance(default, str):
        return text
    def number(word, like):
        # A count stays an integer: the stages refuse 60.0 for cyclic.cycles.
        value = float(word)
        return int(value) if isinstance(like, int) and value.is_integer() else value
    try:
        if isinstance(default, list):
            values = [number(v, default[0] if default else 0.0)
                      for v in text.replace(",", " ").split()]
            if not values:
                raise ValueError
            return values
        return number(text, default)
    except ValueError:
        kind = "a list of numbers" if isinstance(default, list) else "a number"
        raise SweepError(f"variable '{name}' must be {kind}, got '{text}'")


def study_variables(study, path, given):
    declared = study.get("variables", {})
    if not isinstance(declared, dict):
        raise SweepError(f"{path}: 'variables' must map names to {{\"default\": ...}}")
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise SweepError(f"{path}: no variable {', '.join(unknown)} (it has: "
                         f"{', '.join(sorted(declared)) or 'none'})")
    values = {}
    for name, spec in declared.items():
        if not isinstance(spec, dict) or "default" not in spec:
            raise SweepError(f"{path}: variable '{name}' needs a default")
        value = parse_variable(name, spec, given[name]) if name in given else spec["default"]
        if isinstance(value, list):
            if spec.get("order") == "descending":
                value = sorted({float(v) for v in value}, reverse=True)
            if spec.get("min_length") and len(value) < spec["min_length"]:
                raise SweepError(f"variable '{name}' needs at least {spec['min_length']} values")
            if any(not v > 0 for v in value) and spec.get("positive"):
                raise SweepError(f"variable '{name}' must be positive, got {value}")
        elif spec.get("positive") and not value > 0:
            raise SweepError(f"variable '{name}' must be positive, got {value}")
        if "choices" in spec and value not in spec["choices"]:
            raise SweepError(f"variable '{name}' must be one of "
                             f"{', '.join(map(str, spec['choices']))}, got '{value}'")
        if isinstance(value, str):
            values[name] = value
            continue
        if "max" in spec and not isinstance(value, list) and value > spec["max"]:
            raise SweepError(f"variable '{name}' must be at most {spec['max']}, got {value}")
        values[name] = value
    return values


def number_name(value):
    """A number in a checkpoint name: 10 -> 10, 0.5 -> 0p5 (no '.' before .h5)."""
    return f"{value:g}".replace(".", "p") if isinstance(value, (int, float)) else str(value)


def lookup(reference, values, path):
    """`name` or `name[i]` among the variables."""
    name, _, index = reference.partition("[")
    if name not in values:
        raise SweepError(f"{path}: '{reference}' names no variable")
    value = values[name]
    if index:
        try:
            value = value[int(index.rstrip("]"))]
        except (ValueError, IndexError, TypeError):
            raise SweepError(f"{path}: '{reference}' is not an element of '{name}'")
    return value


def substitute(value, values, path):
    """"$name" or "$name[i]" in a setting becomes the variable's value (a number or list)."""
    if isinstance(value, str) and value.startswith("$"):
        return lookup(value[1:], values, path)
    if isinstance(value, dict):
        return {k: substitute(v, values, path) for k, v in value.items()}
    return value


def substitute_name(template, values, path):
    """"{name}" or "{name[i]}" in a point's name becomes the number as number_name writes it."""
    out, rest = "", template
    while "{" in rest:
        before, _, after = rest.partition("{")
        reference, closed, rest = after.partition("}")
        if not closed:
            raise SweepError(f"{path}: unclosed '{{' in the point name '{template}'")
        out += before + number_name(lookup(reference, values, path))
    return out + rest


def resolve_experiment(config, bin_dir):
    """The experiment with every default filled in (dem-config --resolve)."""
    tool = os.path.join(bin_dir, "dem-config")
    done = subprocess.run([tool, "--resolve", config], capture_output=True, text=True)
    if done.returncode != 0:
        raise SweepError(done.stderr.strip() or f"{tool} failed on {config}")
    return json.loads(done.stdout)


def dotted(resolved, key):
    section, _, name = key.partition(".")
    try:
        return resolved[section][name]
    except (KeyError, TypeError):
        raise SweepError(f"the experiment has no key '{key}'")


def modulus_points(resolved):
    """Modulus reduction and damping: one point per modulus.strain_amplitudes value,
    strain-controlled cycles with the rate 4 gamma_a / T, so that every amplitude is cycled with
    the same period T (modulus.cycle_period_s; 0 puts the largest amplitude at
    cyclic.strain_rate)."""
    modulus, cyclic = resolved["modulus"], resolved["cyclic"]
    amplitudes = sorted(set(float(a) for a in modulus["strain_amplitudes"]))
    period = float(modulus["cycle_period_s"]) or 4 * amplitudes[-1] / float(cyclic["strain_rate"])
    out = []
    for amplitude in amplitudes:
        rate = 4 * amplitude / period
        out.append({"name": f"gamma_{amplitude:.2e}", "amplitude": amplitude, "rate": rate,
                    "period": period,
                    "set": {"cyclic.control": "strain", "cyclic.strain_amplitude": amplitude,
                            "cyclic.cycles": int(modulus["cycles"]), "cyclic.strain_rate": rate,
                            "cyclic.rate_mode": "fixed", "cyclic.stop_at_liquefaction": False}})
    return out


# Point lists a study can take from the experiment itself ("expand": NAME).
EXPANSIONS = {"modulus.strain_amplitudes": modulus_points}


def load_study(path, experiment, runs, bin_dir, experiments, given=None, run=None):
    """A side study, with its points resolved: each with its name, stage, input, overrides
    (absolute values, in order) and the checkpoint it writes."""
    try:
        with open(path, encoding="utf-8") as f:
            raw = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise SweepError(f"{path}: {e}")
    if not is_side_study(raw):
        raise SweepError(f"{path}: not a side study (no 'folder' and 'stage')")
    unknown = sorted(set(raw) - STUDY_KEYS)
    if unknown:
        raise SweepError(f"{path}: unknown key(s) {', '.join(unknown)}")
    experiment = experiment or raw.get("experiment")
    if not isinstance(experiment, str):
        raise SweepError(f"{path}: name the base experiment (--experiment NAME)")
    values = study_variables(raw, path, given or {})
    config = os.path.join(experiments, experiment + ".json")
    resolved = resolve_experiment(config, bin_dir)
    run = run or os.path.join(runs, experiment)
    # "{experiment}" puts the folder under RUNS/; other "{name}"s are the study's variables.
    folder_name = substitute_name(raw["folder"], {**values, "experiment": experiment}, path)
    folder = os.path.join(runs, folder_name) if "{experiment}" in raw["folder"] \
        else os.path.join(run, folder_name)
    study = {"name": os.path.splitext(os.path.basename(path))[0], "experiment": experiment,
             "config": config, "run": run, "folder": folder, "resolved": resolved,
             "variables": values, "description": raw.get("description", "")}
    default_stage = raw.get("stage")
    default_from = substitute(raw.get("from", "consolidated"), values, path)
    if not isinstance(default_from, str) or not default_from or "/" in default_from:
        raise SweepError(f"{path}: 'from' must name a checkpoint of the run folder, got "
                         f"'{default_from}'")
    common = substitute(raw.get("set", {}), values, path)
    entries = raw.get("points")
    if not isinstance(entries, list) or not entries:
        raise SweepError(f"{path}: 'points' must list the study's points")
    out = []
    for entry in entries:
        if not isinstance(entry, dict):
            raise SweepError(f"{path}: every point must be an object")
        bad = sorted(set(entry) - POINT_KEYS)
        if bad:
            raise SweepError(f"{path}: unknown point key(s) {', '.join(bad)}")
        if "expand" in entry:
            if entry["expand"] not in EXPANSIONS:
                raise SweepError(f"{path}: 'expand' must be one of {', '.join(EXPANSIONS)}")
            expanded = [(dict(values), p) for p in EXPANSIONS[entry["expand"]](resolved)]
        else:
            each = entry.get("each", {})
            if len(each) > 1:
                raise SweepError(f"{path}: 'each' takes one variable")
            if each:
                (loop, over), = each.items()
                items = substitute(over, values, path)
                if not isinstance(items, list):
                    raise SweepError(f"{path}: 'each' needs a list, got {over}")
                expanded = [({**values, loop: item}, {}) for item in items]
            else:
                expanded = [(dict(values), {})]
        for local, generated in expanded:
            name = generated.get("name") or substitute_name(entry.get("name", ""), local, path)
            if not name:
                raise SweepError(f"{path}: every point needs a 'name'")
            overrides = dict(common)
            overrides.update(generated.get("set", {}))
            overrides.update(substitute(entry.get("set", {}), local, path))
            for key, factor in substitute(entry.get("scale", {}), local, path).items():
                base = overrides[key] if key in overrides else dotted(resolved, key)
                overrides[key] = float(base) * float(factor)
            for key in overrides:
                check_key(path, "set", key)
            stage = substitute(entry.get("stage", default_stage), local, path)
            if isinstance(stage, str):
                stage = {"run": stage}
            if not isinstance(stage, dict) or stage.get("run") not in STAGE_KINDS:
                raise SweepError(f"{path}: a point's 'stage' must be one of "
                                 f"{', '.join(STAGE_KINDS)}")
            if stage["run"] != "experiment":
                try:  # a stage's own arguments are checked here, before any rule is written
                    stage_words(stage)
                except SweepError as e:
                    raise SweepError(f"{path}: point '{name}': {e}")
            source = entry.get("from", default_from)
            point = {"name": name, "stage": stage, "overrides": list(overrides.items()),
                     "from": source, "generated": generated,
                     "checkpoint": os.path.join(folder, name + ".h5")}
            if stage["run"] == "experiment":
                point["checkpoint"] = None
            elif source.startswith("@"):
                point["input"] = os.path.join(folder, source[1:] + ".h5")
            else:
                point["input"] = os.path.join(run, source + ".h5")
            out.append(point)
    names = [p["name"] for p in out]
    if len(set(names)) != len(names):
        raise SweepError(f"{path}: two points have the same name")
    for p in out:
        if p["from"].startswith("@") and p["from"][1:] not in names:
            raise SweepError(f"{path}: point '{p['name']}' starts from '{p['from']}', which "
                             "is no point of the study")
    if raw.get("targets_order") == "reversed":
        out.reverse()
    study["points"] = out
    study["needs"] = sorted({os.path.join(run, n + ".h5") for n in raw.get("needs", [])}
                            | {p["input"] for p in out if p.get("input")
                               and not p["from"].startswith("@")})
    return study


def stage_words(stage):
    """The stage arguments of a point's stage object."""
    kind = stage["run"]
    if kind == "monotonic":
        # pos and neg as in the DAG's checkpoint names (mono_a_pos), for folder names.
        direction = stage.get("direction", "+")
        direction = {"pos": "+", "neg": "-"}.get(direction, direction)
        if direction not in ("+", "-"):
            raise SweepError("a monotonic stage's 'direction' must be +, -, pos or neg")
        return ["--monotonic", direction]
    if kind == "travel":
        return ["--travel", value_text(float(stage["travel"]))]
    if kind == "to-strain":
        # A branch's shear: on to a residual strain, at the cyclic stage's rate.
        if not isinstance(stage.get("strain"), (int, float)) or isinstance(stage["strain"], bool):
            raise SweepError("a to-strain stage needs a 'strain' (a fraction: -0.03 is -3 %)")
        return ["--to-strain", value_text(float(stage["strain"]))]
    if kind in ("consolidation", "reconsolidation"):
        return ["--section", kind]
    return []


# A whole-DAG point's scopes: what of the DAG each seed runs.
EXPERIMENT_SCOPES = ("all", "cons", "findings")


def experiment_rule(study, point, repository, first=True):
    """A whole experiment DAG as one point (make seeds, make ensemble), then its figures and
    report: the DAG's own rules resume it and send its stages through LAUNCH_STAGE. The point
    may set only numerics.seed (the DAG's SEED). Stage "scope" "all" runs the whole DAG; "cons"
    only the specimen, the consolidation and both monotonic shears from it; "findings" the
    whole DAG with the monotonic shears of every point but the study's first stopped at the
    stage's "monotonic_strain" (the DAG's SETS monotonic.max_strain), where the experiment's
    own monotonic.max_strain is larger: what the findings read (the anisotropy A at 1, 2 and 3 %) without
    the strain that only the figures of the first seed show. With a "rate_kind" (make
    ensemble-rate-check) the first point stops there too: its figures are the ensemble's."""
    overrides = dict(point["overrides"])
    if set(overrides) - {"numerics.seed"} or "numerics.seed" not in overrides:
        raise SweepError(f"point '{point['name']}': an experiment point sets numerics.seed only")
    seed = int(overrides["numerics.seed"])
    runs = os.path.dirname(study["run"])
    base = ["$(MAKE)", "--no-print-directory", "-C", repository, f"EXP={study['experiment']}",
            f"RUNS={runs}"]
    scope = point["stage"].get("scope", "all")
    # The seed whose figures are shown runs the experiment's own monotonic.max_strain: the
    # stage's "figure_seed", or, where that is 0 or absent, the study's first point. Naming it
    # lets a subset of an ensemble's seeds run again without a new first seed's long shears.
    figure_seed = point["stage"].get("figure_seed", 0)
    if isinstance(figure_seed, bool) or not isinstance(figure_seed, (int, float)) \
            or figure_seed < 0 or figure_seed != int(figure_seed):
        raise SweepError(f"point '{point['name']}': 'figure_seed' must be a seed (an integer "
                         f"> 0) or 0 for the first point's, got {figure_seed!r}")
    if figure_seed:
        first = seed == int(figure_seed)
    sets = []
    recipe = []
    kind = point["stage"].get("rate_kind", "none")
    if kind != "none":
        # The whole DAG with one stage kind's rate scaled (make ensemble-rate-check): its rate
        # keys go into SETS, and the run folder starts as a copy of the seed's folder in
        # "reuse" (its checkpoints linked, their times kept), so that make re-runs only the
        # stages the scaled keys reach, from the same input checkpoints.
        try:
            scaled = rate_kinds.scaled(kind, study["resolved"],
                                       float(point["stage"].get("rate_factor", 0.0)))
        except (rate_kinds.RateError, TypeError, ValueError) as e:
            raise SweepError(f"point '{point['name']}': {e}")
        sets += [f"{key}={value_text(value)}" for key, value in scaled]
        reuse = point["stage"].get("reuse")
        if reuse:
            name = f"{study['experiment']}-seed{seed}"
            recipe.append("\t" + make_command([
                os.path.join(repository, "pipeline", "make", "rate_kinds.py"),
                "link-run", os.path.join(reuse, name), os.path.join(runs, name)]))
    if scope == "cons":
        folder = os.path.join(runs, f"{study['experiment']}-seed{seed}")
        goals = [os.path.join(folder, "mono_cons_pos.h5"), os.path.join(folder, "mono_cons_neg.h5")]
    elif scope in ("all", "findings"):
        goals = ["run-experiment"]
        # A rate check's seeds read only the findings, the first's figures being the
        # ensemble's: every seed of it stops there.
        if scope == "findings" and (not first or kind != "none"):
            strain = point["stage"].get("monotonic_strain")
            if isinstance(strain, bool) or not isinstance(strain, (int, float)) or strain <= 0:
                raise SweepError(f"point '{point['name']}': scope findings needs a positive "
                                 f"'monotonic_strain', got {strain!r}")
            if float(strain) < float(dotted(study["resolved"], "monotonic.max_strain")):
                sets.insert(0, f"monotonic.max_strain={value_text(float(strain))}")
    else:
        raise SweepError(f"point '{point['name']}': scope must be one of "
                         f"{', '.join(EXPERIMENT_SCOPES)}, not '{scope}'")
    target = "point-" + point["name"]
    dag = base + [f"SEED={seed}"] + ([f"SETS={' '.join(sets)}"] if sets else []) + goals
    figures = base[:-2] + [f"EXP={study['experiment']}-seed{seed}", f"RUNS={runs}",
                           "figures-only"]
    return [f".PHONY: {target}", f"{target}:"] + recipe + [
            "\t$(MAKE) " + make_command(dag[1:]),
            "\t$(MAKE) " + make_command(figures[1:]), ""]


def write_study_makefile(study, bin_dir, repository=None):
    """STUDY_FOLDER/study.mk: one rule per point, each its own make target with a stamp of
    what it depends on, so that make -j runs points side by side, skips finished ones, resumes
    an interrupted study and, with LAUNCH=slurm, runs each point as a Slurm job."""
    folder = study["folder"]
    os.makedirs(folder, exist_ok=True)
    launcher = os.path.join(os.path.dirname(os.path.abspath(__file__)), "launch-stage")
    events = os.path.join(folder, "events.jsonl")
    job_prefix = os.path.relpath(folder, os.path.dirname(study["run"]))
    lines = [f"# Generated by pipeline/make/study.py from the study '{study['name']}' of "
             f"experiment '{study['experiment']}'; do not edit.",
             "# LAUNCH=slurm runs every point as a Slurm job named <folder>/<point>",
             "# (pipeline/make/launch-stage); LAUNCH=local runs the stage command itself.",
             "LAUNCH ?= local",
             "LAUNCH_STAGE = $(if $(filter slurm,$(LAUNCH))," + make_command([launcher])
             + f" --job-name {job_prefix}/$(basename $(notdir $@)) -- )", ""]
    targets, rules = [], []
    first_experiment = True
    for point in study["points"]:
        kind = point["stage"]["run"]
        if kind == "experiment":
            rules += experiment_rule(study, point, repository or REPOSITORY, first_experiment)
            first_experiment = False
            targets.append("point-" + point["name"])
            continue
        executable, group = STAGE_KINDS[kind]
        target = point["checkpoint"]
        stamp = os.path.join(folder, point["name"] + ".overrides.json")
        content = {"sections": {s: study["resolved"].get(s) for s in GROUPS[group]},
                   "stage": point["stage"], "overrides": dict(point["overrides"])}
        write_if_changed(stamp, json.dumps(content, indent=2, sort_keys=True) + "\n")
        command = [os.path.join(bin_dir, executable), "--config", study["config"],
                   "--in", point["input"], "--out", target, "--events", events]
        for key, value in point["overrides"]:
            command += ["--set", f"{key}={value_text(value)}"]
        command += stage_words(point["stage"])
        prerequisites = [point["input"], stamp, os.path.join(bin_dir, executable)]
        # A stage killed while it wrote leaves <out>.tmp.<pid>; the next run starts clean.
        rules += [f"{target}: {' '.join(prerequisites)}",
                  f"\t@rm -f {shlex.quote(target)}.tmp.*",
                  f"\t$(LAUNCH_STAGE){make_command(command)}", ""]
        targets.append(target)
    lines += [".PHONY: study-targets", "study-targets: " + " ".join(targets), ""]
    lines += rules
    lines += ["# Checkpoints are results: never delete them as intermediates.", ".SECONDARY:", ""]
    path = os.path.join(folder, "study.mk")
    write_if_changed(path, "\n".join(lines))
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("command", choices=["makefile", "needs"],
                        help="makefile: write the study's make rules and print their path; "
                        "needs: print the experiment checkpoints a side study starts from")
    parser.add_argument("study", help="study or sweep file (JSON)")
    parser.add_argument("--runs", default="runs")
    parser.add_argument("--bin", default="build/bin")
    parser.add_argument("--experiments", default="experiments")
    parser.add_argument("--experiment", help="base experiment instead of the file's")
    parser.add_argument("--run", help="a side study's run folder instead of RUNS/<experiment>")
    parser.add_argument("--var", action="append", default=[], metavar="NAME=VALUE",
                        help="a side study's variable (repeatable)")
    args = parser.parse_args()
    try:
        with open(args.study, encoding="utf-8") as f:
            raw = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        print(f"study: error: {args.study}: {e}", file=sys.stderr)
        return 1
    try:
        if is_side_study(raw):
            given = {}
            for item in args.var:
                name, equals, value = item.partition("=")
                if not equals:
                    raise SweepError(f"--var needs NAME=VALUE, got '{item}'")
                given[name] = value
            study = load_study(args.study, args.experiment, args.runs, args.bin,
                               args.experiments, given, args.run)
            if args.command == "needs":
                print(" ".join(study["needs"]))
            else:
                print(write_study_makefile(study, args.bin))
        else:
            if args.command == "needs":
                raise SweepError(f"{args.study}: a sweep starts from nothing; it needs no "
                                 "checkpoint")
            sweep = load_sweep(args.study, args.experiment)
            print(write_makefile(sweep, args.runs, args.bin, args.experiments))
    except SweepError as e:
        print(f"study: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
