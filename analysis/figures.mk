# Figures and report of an experiment (make figures EXP=quick|paper). Included by the top-level
# Makefile; works on its own too: make -f analysis/figures.mk figures-only EXP=... BIN=...
#
#   runs/$(EXP)/*.h5 --dem-series/dem-fabric/dem-inspect--> runs/$(EXP)/tables/
#                    --analysis/figures.py--> runs/$(EXP)/figures/fig3..fig9.{png,pdf}
#                    --analysis/report.py---> runs/$(EXP)/report.md
#
# Tables are remade only for checkpoints newer than them (or after the tools change); the
# Python steps always run, as they are quick and read whatever tables exist. Checkpoints that
# are missing are reported as such, so a partial run still gets a report.
BIN ?= build/bin
PYTHON ?= /usr/bin/python3
RUNS ?= runs
EXP ?= quick

FIG_SCRIPTS := $(patsubst %/,%,$(dir $(lastword $(MAKEFILE_LIST))))
FIG_RUN := $(RUNS)/$(EXP)
FIG_TABLES := $(FIG_RUN)/tables
FIG_OUT := $(FIG_RUN)/figures
FIG_STATES := $(basename $(notdir $(wildcard $(FIG_RUN)/*.h5)))
# The material's density range of the experiment, for the relative density in the report's
# summary: this machine's (make density-range), else the published one (paper:
# docs/reproduction/density-range.csv, another: docs/reproduction/density-range-<name>/). A
# seed's run uses its base experiment's, and every paper-<name> the paper's (the same grains
# and law: the range does not depend on how a specimen is generated).
FIG_BASE_EXP := $(firstword $(subst -seed, ,$(EXP)))
FIG_RANGE_EXP := $(if $(filter paper-%,$(FIG_BASE_EXP)),paper,$(FIG_BASE_EXP))
FIG_DENSITY_RANGE := $(firstword $(wildcard $(RUNS)/density-range-$(FIG_RANGE_EXP)/density-range.csv   docs/reproduction/$(if $(filter paper,$(FIG_RANGE_EXP)),,density-range-$(FIG_RANGE_EXP)/)density-range.csv))
# A make ensemble output folder that holds this run's seed (<exp>-seed<n>): the report then says
# where the seed sits among the ensemble's seeds (analysis/seed_in_ensemble.py). The headline:
# make figures EXP=paper-ensemble-seed1 FIG_ENSEMBLE=docs/reproduction/ensemble.
FIG_ENSEMBLE ?=
# The specimen is left out of the fabric: a loose packing may have no contacts to take one of.
FIG_TABLE_FILES := $(foreach s,$(FIG_STATES),$(FIG_TABLES)/$(s).series.csv \
  $(FIG_TABLES)/$(s).inspect.json) \
  $(foreach s,$(filter-out specimen,$(FIG_STATES)),$(FIG_TABLES)/$(s).fabric.json)

.PHONY: figures figures-only figure-tables

# Build first, then a second make: the tools are then plain files whose times tell which
# tables they invalidate (as for the experiment DAG).
figures: build ## figures and report of runs/<EXP>/ (after a run)
	$(MAKE) --no-print-directory -f $(firstword $(MAKEFILE_LIST)) figures-only EXP=$(EXP)

figures-only: figure-tables
	@mkdir -p $(FIG_OUT)
	$(PYTHON) $(FIG_SCRIPTS)/figures.py --tables $(FIG_TABLES) --out $(FIG_OUT) --experiment $(EXP)
	$(PYTHON) $(FIG_SCRIPTS)/report.py --tables $(FIG_TABLES) --figures $(FIG_OUT) \
	  --out $(FIG_RUN)/report.md --experiment $(EXP) \
	  $(if $(wildcard $(FIG_DENSITY_RANGE)),--density-range $(FIG_DENSITY_RANGE)) \
	  $(if $(FIG_ENSEMBLE),--ensemble $(FIG_ENSEMBLE))

# Tables of checkpoints that are gone would make the report count them as present.
FIG_STALE := $(filter-out $(foreach s,$(FIG_STATES),$(FIG_TABLES)/$(s).%),\
  $(wildcard $(FIG_TABLES)/*.series.csv $(FIG_TABLES)/*.lineage.json $(FIG_TABLES)/*.inspect.json \
             $(FIG_TABLES)/*.fabric.csv $(FIG_TABLES)/*.fabric.json))

figure-tables: $(FIG_TABLE_FILES)
	@test -n "$(FIG_STATES)" || { echo "figures: no checkpoints in $(FIG_RUN)/" >&2; exit 1; }
	$(if $(FIG_STALE),rm -f $(FIG_STALE))

$(FIG_TABLES)/%.series.csv $(FIG_TABLES)/%.lineage.json: $(FIG_RUN)/%.h5 $(BIN)/dem-series
	@mkdir -p $(@D)
	$(BIN)/dem-series $< --csv $(FIG_TABLES)/$*.series.csv --json $(FIG_TABLES)/$*.lineage.json

# Written through a temporary so that a failed tool leaves no half table behind for make to
# take as up to date.
$(FIG_TABLES)/%.inspect.json: $(FIG_RUN)/%.h5 $(BIN)/dem-inspect
	@mkdir -p $(@D)
	$(BIN)/dem-inspect $< --json > $@.tmp || { rm -f $@.tmp; exit 1; }
	mv $@.tmp $@

$(FIG_TABLES)/%.fabric.csv $(FIG_TABLES)/%.fabric.json: $(FIG_RUN)/%.h5 $(BIN)/dem-fabric
	@mkdir -p $(@D)
	$(BIN)/dem-fabric $< --plane xz --bins 36 --csv $(FIG_TABLES)/$*.fabric.csv --json \
	  > $(FIG_TABLES)/$*.fabric.json.tmp || { rm -f $(FIG_TABLES)/$*.fabric.json.tmp; exit 1; }
	mv $(FIG_TABLES)/$*.fabric.json.tmp $(FIG_TABLES)/$*.fabric.json
