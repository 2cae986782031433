#!/usr/bin/env python3
"""The loading rate of each stage kind of the DAG, in one place: which experiment keys set it,
which checkpoints its stages start from, and the findings' metrics that depend on it.

Read by pipeline/make/study.py (an ensemble at a scaled rate: the scaled keys become the DAG's
SETS) and analysis/ensemble_rate_check.py (the rates of a pair of ensembles, their shared input
checkpoints and the metrics each kind is judged by).

    rate_kinds.py link-run SOURCE DEST   seeds DEST with SOURCE's checkpoints and stamps (once)

`link-run` gives a new run folder the checkpoints (hard links, or copies across file systems),
parameter stamps, sidecars and event record of a finished one, their times kept: the DAG in
DEST then re-runs only the stages whose stamps its own settings change (SETS) and what follows
them, and starts them from the same input checkpoints. It does nothing where DEST already has
its params/ folder. Standard library only.
"""
import os
import shutil
import sys

# stage kind: the stamp group of its stages (experiment_stamps.GROUPS), its rate keys by the
# section's rate_mode ("fixed": strain_rate; "inertial": the inertial number, with the strain
# rate that caps it), and the checkpoints its stages start from (RESIDUAL: [a] and each branch
# state; RECON: each reconsolidated state).
RESIDUAL = "residual states"
RECON = "reconsolidated states"
KINDS = {
    "consolidation": {"group": "consolidation",
                      "keys": {"fixed": ["consolidation.max_strain_rate"]},
                      "inputs": ["specimen"]},
    "cyclic": {"group": "cyclic",
               "keys": {"fixed": ["cyclic.strain_rate"],
                        "inertial": ["cyclic.target_inertial_number", "cyclic.strain_rate"]},
               "inputs": ["consolidated"]},
    # The cyclic stage from initial liquefaction on, and the branch shears: where
    # cyclic.liquefied_strain_rate is 0 (the same rate throughout) its half is half of
    # cyclic.strain_rate, for the liquefied part alone.
    "liquefied": {"group": "cyclic",
                  "keys": {"fixed": ["cyclic.liquefied_strain_rate"],
                           "inertial": ["cyclic.liquefied_strain_rate"]},
                  "inputs": ["consolidated"]},
    "reconsolidation": {"group": "reconsolidation",
                        "keys": {"fixed": ["reconsolidation.max_strain_rate"]},
                        "inputs": [RESIDUAL]},
    "monotonic": {"group": "monotonic",
                  "keys": {"fixed": ["monotonic.strain_rate"],
                           "inertial": ["monotonic.target_inertial_number",
                                        "monotonic.strain_rate"]},
                  "inputs": ["consolidated", RECON]},
}
UNITS = {"max_strain_rate": "1/s", "strain_rate": "1/s", "liquefied_strain_rate": "1/s",
         "target_inertial_number": "-"}
# A rate key whose 0 means "the rate of this other key".
FALLBACK = {"cyclic.liquefied_strain_rate": "cyclic.strain_rate"}

# The findings' metrics (analysis/ensemble.py's seeds.csv columns) and the paired difference
# within which a rate passes: cycles, strains (fractions), P_s/P_r (fractions), Z, A.
CYCLIC_METRICS = ["N_L", "cycles_to_a", "reversal_strain_1", "reversal_strain_2",
                  "reversal_strain_3", "a_strain", "Ps_zero", "Pr_zero", "Ps_recovery",
                  "Pr_recovery", "Z_recovery"]
A_RESIDUAL = ["A_a", "A_b", "A_c", "A_d", "A_e"]
TOLERANCES = {"N_L": 0.5, "cycles_to_a": 0.5,
              "reversal_strain_1": 0.01, "reversal_strain_2": 0.01, "reversal_strain_3": 0.01,
              "a_strain": 0.01,
              "Ps_zero": 0.03, "Pr_zero": 0.03, "Ps_recovery": 0.03, "Pr_recovery": 0.03,
              "Z_recovery": 0.1,
              "A_cons": 0.05, **{m: 0.05 for m in A_RESIDUAL}}
# Which metrics judge a kind: the consolidation sets every later state; the cyclic stage (and
# the branch shears, which run at its liquefied rate) everything from [a] on, its liquefied
# part everything after the onset; the reconsolidation and the monotonic shear the anisotropy
# they are read by.
METRICS = {
    "consolidation": CYCLIC_METRICS + ["A_cons"] + A_RESIDUAL,
    "cyclic": CYCLIC_METRICS + A_RESIDUAL,
    "liquefied": [m for m in CYCLIC_METRICS if m != "N_L"] + A_RESIDUAL,
    "reconsolidation": A_RESIDUAL,
    "monotonic": ["A_cons"] + A_RESIDUAL,
}


class RateError(Exception):
    pass


def kind_of(name):
    if name not in KINDS:
        raise RateError(f"no stage kind '{name}' (kinds: {', '.join(KINDS)})")
    return KINDS[name]


def rate_keys(name, resolved):
    """The dotted keys that set kind `name`'s rate in an experiment (sections as a dict, every
    default filled in), by its section's rate_mode."""
    kind = kind_of(name)
    section = kind["group"]
    mode = (resolved.get(section) or {}).get("rate_mode", "fixed")
    if mode not in kind["keys"]:
        raise RateError(f"{section}.rate_mode '{mode}': no rate keys for it")
    return kind["keys"][mode]


def value(resolved, key):
    section, _, name = key.partition(".")
    try:
        number = resolved[section][name]
    except (KeyError, TypeError):
        raise RateError(f"the experiment has no key '{key}'")
    if isinstance(number, bool) or not isinstance(number, (int, float)):
        raise RateError(f"{key} is not a number: {number!r}")
    if number == 0 and key in FALLBACK:
        return value(resolved, FALLBACK[key])
    return float(number)


def scaled(name, resolved, factor):
    """[(key, value × factor)] of kind `name`'s rate keys: the SETS of its ensemble at that rate."""
    if not factor > 0:
        raise RateError(f"a rate factor must be positive, got {factor}")
    return [(key, value(resolved, key) * factor) for key in rate_keys(name, resolved)]


def unit(key):
    return UNITS.get(key.partition(".")[2], "")


def link_run(source, dest):
    """Seeds the run folder dest with source's checkpoints, stamps, sidecars and event record,
    times kept; nothing where dest already has params/. Returns the number of files given."""
    if os.path.isdir(os.path.join(dest, "params")):
        return 0
    if not os.path.isdir(os.path.join(source, "params")):
        raise RateError(f"{source}: not a run folder (no params/): run its DAG first")
    staging = dest.rstrip("/") + ".linking"
    shutil.rmtree(staging, ignore_errors=True)
    os.makedirs(os.path.join(staging, "params"))
    count = 0
    for sub in ("", "params"):
        for entry in sorted(os.listdir(os.path.join(source, sub))):
            path = os.path.join(source, sub, entry)
            target = os.path.join(staging, sub, entry)
            if not os.path.isfile(path) or ".tmp" in entry:
                continue
            if entry.endswith(".h5"):
                try:
                    os.link(path, target)  # the stages write a new file and rename it
                except OSError:
                    shutil.copy2(path, target)
            elif sub == "params" or entry.endswith((".xmf", ".jsonl")):
                shutil.copy2(path, target)
            else:
                continue
            count += 1
    os.makedirs(os.path.dirname(os.path.abspath(dest)), exist_ok=True)
    if os.path.isdir(dest):
        # A folder without params/ (a run that never started): the staged files join it.
        for sub in ("params", ""):
            for entry in os.listdir(os.path.join(staging, sub)):
                path = os.path.join(staging, sub, entry)
                if os.path.isfile(path):
                    os.makedirs(os.path.join(dest, sub), exist_ok=True)
                    os.replace(path, os.path.join(dest, sub, entry))
        shutil.rmtree(staging)
    else:
        os.rename(staging, dest)
    return count


def main():
    if len(sys.argv) != 4 or sys.argv[1] != "link-run":
        print("usage: rate_kinds.py link-run SOURCE DEST", file=sys.stderr)
        return 2
    try:
        link_run(sys.argv[2], sys.argv[3])
    except (RateError, OSError) as e:
        print(f"rate_kinds: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
