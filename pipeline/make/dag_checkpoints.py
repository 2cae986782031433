"""The checkpoints of the study's DAG (experiments/dag.mk), by name: experiment_stamps.py writes
them into the run folder's dag.mk for make, and analysis/report.py reads them to say which are
missing, so that the two cannot drift. Standard library only."""

# The residual state the cyclic stage ends at; the branches ([b]..[e]) follow from it.
CYCLIC_STATE = "a"


def residual_states(branches):
    """[a] and the branch states, in the order the branch shears make them."""
    return [CYCLIC_STATE] + list(branches)


def checkpoints(branches):
    """Every checkpoint of the DAG, critical path first: make -j starts the buildable targets in
    this order, so the serial chain a -> b -> ... -> e never waits behind the branches that can
    run beside it."""
    states = residual_states(branches)
    return (["specimen", "consolidated"] + states
            + [name for s in states for name in (f"recon_{s}", f"mono_{s}_pos", f"mono_{s}_neg")]
            + ["mono_cons_pos", "mono_cons_neg"])
