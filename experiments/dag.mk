# The paper's study as a make DAG (design.md): every target is one checkpoint written by one
# stage executable from one input checkpoint. Included by the top-level Makefile with
# EXP, RUNS, BIN and PYTHON set.
#
# specimen -> consolidated -> { mono_cons_{pos,neg} ; a (cyclic) -> b -> c -> d -> e }
# each of a..e -> recon_X -> mono_X_{pos,neg}

# SEED=n runs the same experiment from another specimen seed (numerics.seed) into
# runs/<exp>-seed<n>/, for the spread between specimens (make seeds).
SEED ?=
# SETS="section.key=JSON ..." overrides those keys in the stamps and in the stages of every group
# that reads the section (make ensemble: monotonic.max_strain of all seeds but the first); the
# run folder stays the same, so a change of SETS re-runs the stages it reaches.
SETS ?=
R := $(RUNS)/$(EXP)$(if $(SEED),-seed$(SEED))
CONFIG := $(EXPERIMENTS)/$(EXP).json
SEED_SET := $(if $(SEED),--set numerics.seed=$(SEED))
P := $(R)/params
STAGE_BINS := $(BIN)/dem-specimen $(BIN)/dem-consolidate $(BIN)/dem-cyclic $(BIN)/dem-shear
# LAUNCH=slurm puts pipeline/make/launch-stage in front of every stage command, so that each stage
# runs as a Slurm job named after its checkpoint (<exp>/<checkpoint>; docs/cluster.md). With
# LAUNCH=local this is empty and make runs the stage command itself.
LAUNCH_STAGE = $(if $(filter slurm,$(LAUNCH)),pipeline/make/launch-stage --job-name \
  $(patsubst $(RUNS)/%,%,$(basename $@)) -- )

# Parameter stamps and the branch list, regenerated from the experiment file on every make;
# a stamp's time changes only when its content does.
$(R)/dag.mk: $(CONFIG) pipeline/make/experiment_stamps.py FORCE
	@mkdir -p $(R)
	@$(PYTHON) pipeline/make/experiment_stamps.py $(CONFIG) $(R) $(SEED) $(foreach s,$(SETS),--set '$(s)')
-include $(R)/dag.mk

# Critical path first (pipeline/make/dag_checkpoints.py, which the report reads too).
CHECKPOINTS := $(foreach c,$(CHECKPOINT_NAMES),$(R)/$(c).h5)

.PHONY: experiment FORCE
experiment: $(CHECKPOINTS)
FORCE:

$(R)/specimen.h5: $(P)/specimen.json $(BIN)/dem-specimen
	$(LAUNCH_STAGE)$(BIN)/dem-specimen --config $(CONFIG) $(SEED_SET) $(SET_specimen) --out $@

$(R)/consolidated.h5: $(R)/specimen.h5 $(P)/consolidation.json $(BIN)/dem-consolidate
	$(LAUNCH_STAGE)$(BIN)/dem-consolidate --config $(CONFIG) $(SEED_SET) $(SET_consolidation) --in $< --out $@ --section consolidation

$(R)/mono_cons_%.h5: $(R)/consolidated.h5 $(P)/monotonic.json $(BIN)/dem-shear
	$(LAUNCH_STAGE)$(BIN)/dem-shear --config $(CONFIG) $(SEED_SET) $(SET_monotonic) --in $< --out $@ --monotonic $(if $(filter pos,$*),+,-)

$(R)/a.h5: $(R)/consolidated.h5 $(P)/cyclic.json $(BIN)/dem-cyclic
	$(LAUNCH_STAGE)$(BIN)/dem-cyclic --config $(CONFIG) $(SEED_SET) $(SET_cyclic) --in $< --out $@

# Branch X continues from the previous branch (the first from a) on to its residual strain.
define branch_rule
$(R)/$(1).h5: $(R)/$(BRANCH_FROM_$(1)).h5 $(P)/branches.json $(BIN)/dem-shear
	$$(LAUNCH_STAGE)$(BIN)/dem-shear --config $(CONFIG) $(SEED_SET) $$(SET_branches) --in $$< --out $$@ --to-strain $(BRANCH_STRAIN_$(1))
endef
$(foreach b,$(BRANCHES),$(eval $(call branch_rule,$(b))))

$(R)/recon_%.h5: $(R)/%.h5 $(P)/reconsolidation.json $(BIN)/dem-consolidate
	$(LAUNCH_STAGE)$(BIN)/dem-consolidate --config $(CONFIG) $(SEED_SET) $(SET_reconsolidation) --in $< --out $@ --section reconsolidation

$(R)/mono_%_pos.h5: $(R)/recon_%.h5 $(P)/monotonic.json $(BIN)/dem-shear
	$(LAUNCH_STAGE)$(BIN)/dem-shear --config $(CONFIG) $(SEED_SET) $(SET_monotonic) --in $< --out $@ --monotonic +

$(R)/mono_%_neg.h5: $(R)/recon_%.h5 $(P)/monotonic.json $(BIN)/dem-shear
	$(LAUNCH_STAGE)$(BIN)/dem-shear --config $(CONFIG) $(SEED_SET) $(SET_monotonic) --in $< --out $@ --monotonic -

# Checkpoints are results: never delete them as intermediates.
.SECONDARY:
