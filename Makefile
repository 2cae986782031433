# Entry points for users and CI; `make help` lists them. The build itself is CMake (Release by
# default). A target's `## ` comment is its line in `make help`.
PYTHON ?= /usr/bin/python3
BUILD ?= build
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
SHARED ?= $(abspath ../shared)
BENCH_STEPS ?= 2000
EXP ?= quick
EXPERIMENTS ?= experiments
RUNS ?= runs
BIN := $(BUILD)/bin
# Where the stages of the DAG targets (run-experiment, quick, paper, sweep, calibrate and the
# side studies: rate-check, rate-ladder, recovery-check, liquefaction-check, modulus-curve, seeds,
# ensemble)
# run: local, here; slurm, each as a Slurm job through pipeline/make/launch-stage and srun, with
# SLURM_PARTITION, SLURM_ACCOUNT, SLURM_TIME and SRUN_ARGS when set (docs/cluster.md).
LAUNCH ?= local
ifneq ($(filter-out local slurm,$(LAUNCH)),)
$(error LAUNCH must be local or slurm, not '$(LAUNCH)')
endif

.PHONY: all help deps build test test-sanitize bench stress soak bench-accuracy reproduction seeds timeline ensemble-timeline \
  ensemble ensemble-density ensemble-rate-check ensemble-rate-kind rate-check rate-ladder dashpot-diagnostics liquefaction-check recovery-check clean format quick paper paper-lab-void-ratio run-experiment docs-reference sweep \
  calibrate modulus-curve modulus-curve-only density-range bench-states stage-rates fuzz-scenes

all: quick ## the default: install missing packages, build, run the quick study with figures

help: ## this list
	@awk -F':.*## ' '/^[a-zA-Z][a-zA-Z0-9_-]*:.*## / {printf "  make %-20s %s\n", $$1, $$2}' \
	  $(MAKEFILE_LIST)
	@echo "Variables: EXP=<name> (experiments/<name>.json; default quick), RUNS (runs), BUILD (build),"
	@echo "  JOBS (parallel compile jobs), PYTHON (/usr/bin/python3); make -j2 runs DAG branches side by side."
	@echo "  LAUNCH=slurm runs every stage as a Slurm job (srun), with SLURM_PARTITION, SLURM_ACCOUNT,"
	@echo "  SLURM_TIME (srun --time) and SRUN_ARGS (more srun options) when set; scripts/slurm-local"
	@echo "  up|down|status runs a one-node cluster on this machine to try it: docs/cluster.md."

# Build first, then let a second make decide what is stale: the binaries are then plain files
# whose times tell which checkpoints they invalidate.
quick: build ## the 1,000-grain study: DAG, figures, runs/quick/report.md (minutes)
	$(MAKE) --no-print-directory run-experiment EXP=quick
	$(MAKE) --no-print-directory figures-only EXP=quick

paper: build ## the 10,000-grain study of the paper, its specimen at Toyoura's relative density in this law's terms: DAG, figures, report
	$(MAKE) --no-print-directory run-experiment EXP=paper
	$(MAKE) --no-print-directory figures-only EXP=paper

paper-lab-void-ratio: build ## the same study at the paper's laboratory void ratio e0 = 0.743: DAG, figures, report
	$(MAKE) --no-print-directory run-experiment EXP=paper-lab-void-ratio
	$(MAKE) --no-print-directory figures-only EXP=paper-lab-void-ratio

# Figures and report: make figures EXP=quick|paper (after a run).
include analysis/figures.mk

# The DAG (and its parameter stamps) is read only when an experiment is being run.
run-experiment: ## the DAG of experiments/<EXP>.json into runs/<EXP>/ (checkpoints only)
ifneq ($(filter run-experiment experiment $(RUNS)/%,$(MAKECMDGOALS)),)
run-experiment: experiment
include experiments/dag.mk
endif

deps: ## install missing Debian packages (scripts/install-deps)
	@scripts/install-deps

$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

build: deps $(BUILD)/CMakeCache.txt ## configure and build every executable into build/bin/
	cmake --build $(BUILD) -j $(JOBS)

test: build ## build and run every test (CTest)
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# The tools' tests (ProvenanceTools) and the generation test (SpecimenGeneration, a few
# thousand grain-steps of stage binaries) are left out to keep CI short; the unit tests are
# what the sanitizers check. A unity build (a few sources compiled as one) parses the heavy
# headers once per batch: 281 s instead of 413 s on 2 cores, which keeps CI inside 15 minutes.
test-sanitize: deps ## the unit tests under AddressSanitizer + UndefinedBehaviorSanitizer
	cmake -S . -B $(BUILD)-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEM_SANITIZE=ON \
	  -DCMAKE_UNITY_BUILD=ON
	cmake --build $(BUILD)-sanitize -j $(JOBS) --target engine_tests pipeline_tests
	ctest --test-dir $(BUILD)-sanitize --output-on-failure -j $(JOBS) -L "engine|pipeline" -E "ProvenanceTools|SpecimenGeneration"

# The tiny DAG, a two-point sweep and the side studies rate-ladder and rate-check as Slurm jobs
# on a single-node cluster of this machine
# (scripts/slurm-local; installs the Debian packages slurm-wlm and munge when missing; needs
# root), checked state hash by state hash against a local run; the cluster is down after.
.PHONY: test-slurm
test-slurm: build ## the tiny DAG, a sweep and two side studies as Slurm jobs on a local cluster, against a local run
	bash tests/e2e/slurm_tiny_dag.sh $(CURDIR) $(BUILD) $(PYTHON)

bench: build ## throughput benchmark on the shared packings (docs/performance.md)
	$(PYTHON) bench/run_suite.py --bin $(BUILD)/bin/dem-bench --shared $(SHARED) --steps $(BENCH_STEPS)

# Time-step sweep 0.05 .. 1.5 x the critical estimate under shear, with the stability guard,
# then the long soak.
# Random valid scenes (materials and numerics from the schema's edges, 200 grains) through
# generation, consolidation and shear: each completes within the energy closure or is refused
# before its first step (docs/reliability.md). FUZZ_SCENES random scenes besides the named ones.
FUZZ_SCENES ?= 300
FUZZ_SEED ?= 1
fuzz-scenes: build ## FUZZ_SCENES random scenes (300) and the named edge scenes at the default step: runs/fuzz-scenes/table.md
	$(PYTHON) tests/e2e/fuzz_scenes.py --bin $(BIN) --config $(EXPERIMENTS)/tiny.json \
	  --work $(RUNS)/fuzz-scenes --named --scenes $(FUZZ_SCENES) --seed $(FUZZ_SEED) --jobs $(JOBS) \
	  --table $(RUNS)/fuzz-scenes/table.md

stress: build ## time-step sweep under the stability guards, then the soak
	$(BUILD)/bin/dem-stress-dt --packing $(SHARED)/bench/packing_N4000.csv
	$(MAKE) --no-print-directory soak

# Long soak: SOAK_EXP's cyclic stage for SOAK_CYCLES cycles from its consolidated
# checkpoint (built first if missing): exit 0, energy closure within the warning threshold,
# resident memory flat. Writes $(RUNS)/soak/soak.json.
SOAK_EXP ?= quick
SOAK_CYCLES ?= 50
soak: build ## SOAK_CYCLES cycles of SOAK_EXP's cyclic stage: closure, flat memory
	$(MAKE) --no-print-directory EXP=$(SOAK_EXP) $(RUNS)/$(SOAK_EXP)/consolidated.h5
	$(PYTHON) bench/soak_cyclic.py --bin $(BIN) --exp $(EXPERIMENTS)/$(SOAK_EXP).json \
	  --in $(RUNS)/$(SOAK_EXP)/consolidated.h5 --out $(RUNS)/soak-$(SOAK_EXP) --cycles $(SOAK_CYCLES)

# Run time against error: every numerical setting of the shear stages against the
# most conservative one, on a consolidated specimen of BENCH_EXP (experiments/accuracy.json:
# the headline's law and generation at 1,000 grains, whose monotonic shear has converged at the
# reference's 1 1/s; docs/performance.md). About 20 min on a quiet 2-core machine with
# BENCH_JOBS=2 for the full grid; not part of CI. Resumes where it stopped; writes
# $(BENCH_OUT)/accuracy.csv, accuracy.png and prints the chosen defaults. A one-minute check
# of the machinery: make bench-accuracy BENCH_GRID=smoke BENCH_EXP=tiny BENCH_ARGS="--csr 0.4"
# (BENCH_ARGS=--plan lists the runs with estimated times instead).
BENCH_EXP ?= accuracy
BENCH_GRID ?= full
BENCH_OUT ?= $(RUNS)/bench-accuracy$(if $(filter-out full,$(BENCH_GRID)),-$(BENCH_GRID))
BENCH_JOBS ?= 1
BENCH_ARGS ?=
bench-accuracy: build ## run time against error of the shear stages' settings
	$(PYTHON) bench/bench_accuracy.py --exp $(EXPERIMENTS)/$(BENCH_EXP).json --bin $(BIN) \
	  --out $(BENCH_OUT) --grid $(BENCH_GRID) --jobs $(BENCH_JOBS) $(BENCH_ARGS)

# Side studies (experiments/studies/<name>.json): pipeline/make/study.py writes one make rule
# per point into the study's folder (study.mk), the experiment's DAG makes the checkpoints the
# study starts from, then make runs the points: side by side with -j, never a finished one
# again, resuming after an interruption, and each as a Slurm job with LAUNCH=slurm. The
# analysis script named after the study then reads the points and writes the tables.
STUDY = $(PYTHON) pipeline/make/study.py
STUDY_ARGS = --experiment $(EXP) --runs $(RUNS) --bin $(BIN) --experiments $(EXPERIMENTS)
# $(call run_study,study file,more arguments of study.py)
# The '+' marks the line as a recursive make: the $(MAKE) of an expanded call is not seen as
# one, and without it the study's make ran its points one at a time (jobserver unavailable).
define run_study
	@+mk=$$($(STUDY) makefile $(1) $(STUDY_ARGS) $(2)) && \
	  needs=$$($(STUDY) needs $(1) $(STUDY_ARGS) $(2)) && \
	  { [ -z "$$needs" ] || $(MAKE) --no-print-directory EXP=$(EXP) $$needs; } && \
	  $(MAKE) --no-print-directory -f $$mk study-targets
endef

# The cyclic stage and the monotonic shear again at half their rates from the same consolidated
# state, the monotonic shear also with a 5 % longer time step (its chaos floor): the change of
# the stress path and the monotonic error (runs/<exp>/rate-check/rate_check.md, in the report).
rate-check: build ## EXP's cyclic and monotonic stages again at half the rate, against the chaos floor
	$(call run_study,experiments/studies/rate-check.json)
	$(PYTHON) analysis/rate_check.py --run $(RUNS)/$(EXP) --config $(EXPERIMENTS)/$(EXP).json \
	  --bin $(BIN)

# The consolidation, the reconsolidation at [a] and the branch shear a -> b again at half their
# rates and with a 5 % longer time step (the chaos floor), each state then sheared
# monotonically to 5 % (runs/<exp>/rate-check/stages/stage_rates.md, in the report). One thread
# per point; paper scale: about 10 min on 2 cores.
stage-rates: build ## EXP's consolidation, reconsolidation and branch shear at half their rates, against the chaos floor
	$(call run_study,experiments/studies/stage-rates.json)
	$(PYTHON) analysis/stage_rates.py --run $(RUNS)/$(EXP) --bin $(BIN)

# A monotonic shear at each rate of RATES (1/s) to LADDER_STRAIN: each rate against the next
# slower one and the fastest against its chaos floor
# (runs/<exp>/rate-check/ladder-<LADDER_FROM>-<LADDER_SENSE>/ladder.md, in the report). It
# starts from LADDER_FROM (consolidated: the shear after consolidation; recon_a, or any other
# recon_<state>: after reconsolidation) and shears in LADDER_SENSE (pos or neg). One thread per
# point, so make -j2 runs two side by side; paper scale, default ladder: about 25 min on 2 cores.
# LADDER_RUN names another folder with that checkpoint, such as a sweep point's
# (runs/quick-widening/walls_true), sheared with EXP's settings.
RATES ?= 10 5 2 1
LADDER_STRAIN ?= 0.05
LADDER_RUN ?= $(RUNS)/$(EXP)
LADDER_FROM ?= consolidated
LADDER_SENSE ?= pos
rate-ladder: build ## EXP's monotonic shear from LADDER_FROM in LADDER_SENSE at RATES (1/s) to LADDER_STRAIN: the converged rate, its cost
	$(call run_study,experiments/studies/rate-ladder.json,--run $(LADDER_RUN) \
	  --var "rates=$(RATES)" --var strain=$(LADDER_STRAIN) --var start=$(LADDER_FROM) \
	  --var sense=$(LADDER_SENSE))
	$(PYTHON) analysis/rate_ladder.py --run $(LADDER_RUN) --bin $(BIN) --rates "$(RATES)" \
	  --strain $(LADDER_STRAIN) --from $(LADDER_FROM) --sense $(LADDER_SENSE)

# What gives the paper's loops at e0 = 0.743 (EXP=paper-lab-void-ratio): the cyclic stage with
# the shear dashpot off while sliding, with beta 0.1 and at 20 1/s, and the monotonic ladder at
# RATES with the shear dashpot off while sliding (runs/<exp>/diagnostics/diagnostics.md, in the
# report). Paper scale: three cyclic stages and a ladder, about an hour on 2 cores.
dashpot-diagnostics: build ## EXP's cyclic stage and rate ladder with dashpot_mode 2, beta 0.1 and at 20 1/s
	$(call run_study,experiments/studies/dashpot-diagnostics.json,--var "rates=$(RATES)")
	$(PYTHON) analysis/dashpot_diagnostics.py --run $(RUNS)/$(EXP) --bin $(BIN) --rates "$(RATES)"

# The cyclic stage from the same consolidated state continued until initial liquefaction (at
# most LIQ_CYCLES cycles), for a specimen that does not liquefy within cyclic.cycles: its event
# (runs/<exp>/liquefaction-check/events.jsonl) gives the cycles to liquefaction in the report.
LIQ_CYCLES ?= 60
liquefaction-check: build ## EXP's cyclic stage continued until initial liquefaction
	$(call run_study,experiments/studies/liquefaction-check.json,--var cycles=$(LIQ_CYCLES))

# The cyclic stage from the consolidated state to initial liquefaction, then sheared on one way
# over RECOVERY_TRAVEL of strain at cyclic.strain_rate and at half of it: how much strain the
# liquefied specimen needs to regain p' (runs/<exp>/recovery-check/recovery_check.md).
RECOVERY_TRAVEL ?= 0.3
recovery-check: build ## EXP's liquefied state sheared on one way: the strain its p' takes to recover
	$(call run_study,experiments/studies/recovery-check.json,--var travel=$(RECOVERY_TRAVEL))
	$(PYTHON) analysis/recovery_check.py --run $(RUNS)/$(EXP) --config $(EXPERIMENTS)/$(EXP).json \
	  --bin $(BIN) --travel $(RECOVERY_TRAVEL)

timeline: ## EXP's stages on the machine: span, idle core-seconds, critical path (CORES=2)
	$(PYTHON) analysis/stage_timeline.py $(RUNS)/$(EXP)/events.jsonl $(if $(CORES),--cores $(CORES))
ensemble-timeline: ## make ensemble's seeds of EXP as one schedule: span, idle core-seconds, critical path (SEEDS, CORES)
	$(PYTHON) analysis/stage_timeline.py $(foreach s,$(ENSEMBLE_SEEDS),$(RUNS)/$(EXP)-seed$(s)/events.jsonl) \
	  $(if $(CORES),--cores $(CORES))

# Specimen-to-specimen spread: the whole DAG, figures and report for every seed of
# SEEDS (runs/<exp>-seed<n>/, numerics.seed overridden in every stage), then the table of the
# anisotropy per seed with its noise floor: runs/<exp>-seeds.md. SEED_SCOPE=cons runs only
# what the noise floor needs (specimen, consolidation, both monotonic shears from it);
# SEED_RUNS adds finished run folders of other seeds to the table (e.g. runs/paper, seed 1).
SEEDS ?= 1 2 3
SEED_SCOPE ?= all
SEED_RUNS ?=
seeds: build ## the DAG of EXP once per seed in SEEDS, and the anisotropy spread
	$(call run_study,experiments/studies/seeds.json,--var "seeds=$(SEEDS)" --var scope=$(SEED_SCOPE))
	$(PYTHON) analysis/seed_spread.py --runs $(SEED_RUNS) $(foreach s,$(SEEDS),$(RUNS)/$(EXP)-seed$(s)) \
	  --out $(RUNS)/$(EXP)-seeds.md

# The findings over an ensemble of specimens: the whole DAG, figures and report for
# every seed of SEEDS (runs/<exp>-seed<n>/, shared with make seeds; default 1 2 for tiny, 1-8
# otherwise), then analysis/ensemble.py's tables and figures in ENSEMBLE_OUT: seeds.csv,
# summary.csv (median, bootstrap CI, the paper's value, calibrated or predicted, verdict),
# ensemble.md, series/a_seed<n>.csv, stages.csv. ENSEMBLE_SCOPE=findings (the default) stops
# the monotonic shears of every seed but the first at ENSEMBLE_STRAIN (A is read at 1, 2 and 3 %; the
# first seed, or ENSEMBLE_FIGURE_SEED where set, keeps the experiment's monotonic.max_strain for
# Figs 7-8: set it to rerun a subset of an ensemble's seeds); all runs every seed in
# full. ENSEMBLE_CALIBRATED names the calibrated metrics (default: experiments/reference/paper-values.json's
# list). Publishing the paper's ensemble: ENSEMBLE_OUT=docs/reproduction/ensemble.
# ENSEMBLE_OUT keeps each seed's tables (seeds/<EXP>-seed<n>/tables/); ENSEMBLE_WITH names
# seeds of an earlier make ensemble into the same ENSEMBLE_OUT, made by the same engine, whose
# run folders may be gone: they join the tables without running (SEEDS="5 6 7 8"
# ENSEMBLE_WITH="1 2 3 4" adds four seeds to four published ones; the figure seed is then the
# first of ENSEMBLE_WITH, so that none of SEEDS shears to the full strain).
ENSEMBLE_SEEDS = $(if $(filter file,$(origin SEEDS)),$(if $(filter tiny,$(EXP)),1 2,1 2 3 4 5 6 7 8),$(SEEDS))
ENSEMBLE_SCOPE ?= findings
ENSEMBLE_STRAIN ?= 0.03
ENSEMBLE_FIGURE_SEED ?= 0
ENSEMBLE_OUT ?= $(RUNS)/$(EXP)-ensemble
ENSEMBLE_CALIBRATED ?=
ENSEMBLE_WITH ?=
# The figure seed: ENSEMBLE_FIGURE_SEED where set, else the first of ENSEMBLE_WITH (an earlier
# run's first seed), else 0 (the study's first point).
ENSEMBLE_FIGURE = $(if $(filter-out 0,$(ENSEMBLE_FIGURE_SEED)),$(ENSEMBLE_FIGURE_SEED),$(if $(ENSEMBLE_WITH),$(firstword $(ENSEMBLE_WITH)),0))
ensemble: build ## the DAG of EXP once per seed in SEEDS, then the findings' median, CI and verdict over the seeds (runs/<EXP>-ensemble/)
	$(call run_study,experiments/studies/ensemble.json,--var "seeds=$(ENSEMBLE_SEEDS)" \
	  --var scope=$(ENSEMBLE_SCOPE) --var strain=$(ENSEMBLE_STRAIN) \
	  --var figure_seed=$(ENSEMBLE_FIGURE))
	$(PYTHON) analysis/ensemble.py $(foreach s,$(ENSEMBLE_SEEDS),$(RUNS)/$(EXP)-seed$(s)) \
	  $(foreach s,$(ENSEMBLE_WITH),$(ENSEMBLE_OUT)/seeds/$(EXP)-seed$(s)) \
	  --out $(ENSEMBLE_OUT) $(if $(ENSEMBLE_CALIBRATED),--calibrated $(ENSEMBLE_CALIBRATED)) \
	  $(if $(wildcard $(FIG_DENSITY_RANGE)),--density-range $(FIG_DENSITY_RANGE))

# N(D_r): N_L and cycles to [a] against the relative density, one point per ensemble
# (make ensemble's output folders in ENSEMBLES), into DENSITY_OUT: density_points.csv,
# density_seeds.csv, n_dr.md, n_dr.png (analysis/ensemble_density.py; reads only).
ENSEMBLES ?=
DENSITY_OUT ?= $(RUNS)/ensemble-density
ensemble-density: ## N_L and cycles to [a] against D_r over the ENSEMBLES folders of make ensemble: DENSITY_OUT/n_dr.md
	@test -n "$(ENSEMBLES)" || { echo "ensemble-density: set ENSEMBLES to make ensemble's output folders" >&2; exit 2; }
	$(PYTHON) analysis/ensemble_density.py $(ENSEMBLES) --out $(DENSITY_OUT)

# The rate of each stage kind chosen on the ensemble: the ensemble of make ensemble (run first,
# resumed), then for each kind of RATE_KINDS (default RATE_KIND, cyclic; also consolidation,
# liquefied, reconsolidation, monotonic) the same seeds again with that kind's rate keys halved
# (pipeline/make/rate_kinds.py; the cyclic stage's, where cyclic.liquefied_strain_rate is 0,
# also halve its liquefied part and the branch shears) into $(RUNS)/<EXP>-rate-<kind>/<EXP>-seed<n>/: each seed's folder starts
# as a copy of its ensemble folder, its checkpoints linked, so only that kind's stages and what
# follows them run again, from the same input checkpoints. Then analysis/ensemble_rate_check.py
# pairs the runs by seed: ENSEMBLE_OUT/rate_check.csv (the median paired difference of each
# metric the kind is judged by, its bootstrap CI, the tolerance, the verdict), rate_check.md
# and rate_check_pairs.csv. RATE_FACTOR (default 0.5) scales the rate keys instead by another
# factor below 1: a factor within 10^-6 of 1 changes no rate that matters, so its pairs measure
# how far two runs of one rate drift apart (the chaos floor a metric's tolerance must clear);
# its runs go to $(RUNS)/<EXP>-rate-<kind>-x<factor>/.
RATE_KIND ?= cyclic
RATE_KINDS ?= $(RATE_KIND)
RATE_FACTOR ?= 0.5
RATE_RUNS = $(RUNS)/$(EXP)-rate-$(1)$(if $(filter-out 0.5,$(RATE_FACTOR)),-x$(RATE_FACTOR))
ensemble-rate-check: build ## the ensemble again with each stage kind of RATE_KINDS (cyclic) at half its rate, paired by seed: ENSEMBLE_OUT/rate_check.csv
	$(MAKE) --no-print-directory -o build ensemble
	+@for kind in $(RATE_KINDS); do \
	  $(MAKE) --no-print-directory -o build ensemble-rate-kind RATE_KIND=$$kind || exit 1; \
	done
	$(PYTHON) analysis/ensemble_rate_check.py $(foreach s,$(ENSEMBLE_SEEDS),$(RUNS)/$(EXP)-seed$(s)) \
	  $(foreach k,$(RATE_KINDS),--half $(k)=$(call RATE_RUNS,$(k))) --out $(ENSEMBLE_OUT) \
	  --config $(EXPERIMENTS)/$(EXP).json --bin $(BIN)

# One kind of ensemble-rate-check: its half-rate ensemble (no tables).
ensemble-rate-kind:
	$(call run_study,experiments/studies/ensemble-rate-check.json,--runs $(call RATE_RUNS,$(RATE_KIND)) \
	  --var "seeds=$(ENSEMBLE_SEEDS)" --var scope=$(ENSEMBLE_SCOPE) --var strain=$(ENSEMBLE_STRAIN) \
	  --var kind=$(RATE_KIND) --var factor=$(RATE_FACTOR) --var reuse=$(RUNS))

# The cyclic stage's rate before initial liquefaction over seeds: ONSET_SWEEP's cyclic stages
# stopped at initial liquefaction per seed and rate (make sweep), then
# analysis/onset_rate_check.py pairs each rate with its half by seed: onset_rates.csv,
# onset_rate_check.csv (rate_check.csv's columns for N_L) and onset_rate_check.md in the
# sweep's folder.
ONSET_SWEEP ?= experiments/sweeps/paper-onset-rates.json
ONSET_OUT = $(RUNS)/$(basename $(notdir $(ONSET_SWEEP)))
onset-rate-check: build ## ONSET_SWEEP's cyclic stages to initial liquefaction per seed and rate, each rate against its half by seed (runs/<sweep>/onset_rate_check.md)
	$(MAKE) --no-print-directory -o build sweep SWEEP=$(ONSET_SWEEP)
	$(PYTHON) analysis/onset_rate_check.py $(ONSET_OUT) --out $(ONSET_OUT) --bin $(BIN)

# Parameter sweeps: every combination of a sweep file's values is a branch of one DAG, and a
# stage whose inputs several branches share runs once (pipeline/make/study.py). Results and the
# summary table go to $(RUNS)/<sweep file's stem>/; make -j N runs N stages side by side.
# SWEEP_EXP=<name> runs the sweep on another base experiment than the file's, into
# $(RUNS)/<stem>-<name>/ (the liquefaction curve at paper scale: SWEEP_EXP=paper).
SWEEP ?=
SWEEP_EXP ?=
SWEEP_NAME = $(basename $(notdir $(SWEEP)))$(if $(SWEEP_EXP),-$(SWEEP_EXP))
SWEEP_EXP_ARG = $(if $(SWEEP_EXP),--experiment $(SWEEP_EXP))
sweep: build ## SWEEP=<file> [SWEEP_EXP=<name>]: the sweep's branches and summary (runs/<stem>/)
	@test -n "$(SWEEP)" || { echo "make sweep: name the sweep file, SWEEP=<file>" >&2; exit 2; }
	$(STUDY) makefile $(SWEEP) $(SWEEP_EXP_ARG) --runs $(RUNS) --bin $(BIN) \
	  --experiments $(EXPERIMENTS)
	$(MAKE) --no-print-directory -f $(RUNS)/$(SWEEP_NAME)/sweep.mk sweep-targets
	$(PYTHON) analysis/sweep_summary.py $(SWEEP) $(SWEEP_EXP_ARG) --runs $(RUNS) --bin $(BIN)

# The generation's two knobs scanned for EXP: specimen, consolidation and cyclic shear per
# point, the table and figure in $(RUNS)/<EXP>-calibration/ (experiments/paper.calibration.md).
calibrate: build ## scan the generation knobs of <EXP> (experiments/sweeps/<EXP>-calibration.json)
	$(MAKE) --no-print-directory sweep SWEEP=$(EXPERIMENTS)/sweeps/$(EXP)-calibration.json

# The engine's cost in the states the cyclic stage runs through (EXP's consolidated specimen,
# at initial liquefaction, flowing at zero stress after it), one and two threads
# (docs/performance.md, bench-states table; experiments/studies/bench-states.json).
BENCH_TRAVEL ?= 0.01
bench-states: build ## ns per particle-step before and after liquefaction, 1 and 2 threads (EXP)
	$(call run_study,experiments/studies/bench-states.json,--var travel=$(BENCH_TRAVEL))
	$(PYTHON) bench/states_suite.py --bin $(BUILD)/bin/dem-bench --experiment $(EXP) \
	  --config $(EXPERIMENTS)/$(EXP).json --steps $(BENCH_STEPS) \
	  --state consolidated=$(RUNS)/$(EXP)/consolidated.h5 \
	  --state liquefied=$(RUNS)/$(EXP)/bench-states/liquefied.h5 \
	  --state flowing=$(RUNS)/$(EXP)/bench-states/flowing.h5

# The material's density range (experiments/sweeps/density-range.json on EXP's grains and
# walls): e_max, generated with Table 1's friction from the start, and e_min, frictionless, both
# to the generation pressure and held in equilibrium, for three seeds; then the table and the
# relative densities (runs/density-range-<EXP>/density-range.csv and .md).
density-range: build ## EXP's e_max and e_min over three seeds, and D_r in this law's terms
	$(MAKE) --no-print-directory sweep SWEEP=$(EXPERIMENTS)/sweeps/density-range.json SWEEP_EXP=$(EXP)
	$(PYTHON) analysis/density_range.py $(EXPERIMENTS)/sweeps/density-range.json --experiment $(EXP) \
	  --runs $(RUNS)

# Modulus reduction and damping: strain-controlled cycles at each of the experiment's
# modulus.strain_amplitudes, each a branch from $(RUNS)/<EXP>/consolidated.h5 (built first if
# missing) and its own make target, so that make -j N runs N amplitudes side by side. Writes
# $(RUNS)/<EXP>-modulus/modulus_damping.csv, modulus_curve.md and modulus_curve.png.
MODULUS_OUT = $(RUNS)/$(EXP)-modulus
modulus-curve: build ## G/G_max and damping against strain amplitude for EXP (runs/<EXP>-modulus/)
	$(MAKE) --no-print-directory modulus-curve-only

modulus-curve-only: ## modulus-curve with the binaries as they are (no build)
	$(call run_study,experiments/studies/modulus-curve.json)
	$(PYTHON) analysis/modulus_curve.py --config $(EXPERIMENTS)/$(EXP).json \
	  --run $(RUNS)/$(EXP) --out $(MODULUS_OUT) --bin $(BIN)

# Publish a finished run's outcome (report, Figures 3-9, series, roses, event records, state
# hashes; not the checkpoints) into REPRO_OUT: make reproduction [REPRO_EXP=paper].
REPRO_EXP ?= paper
REPRO_OUT ?= docs/reproduction
reproduction: ## publish runs/<REPRO_EXP>'s outcome into docs/reproduction/
	$(PYTHON) analysis/publish_reproduction.py --run $(RUNS)/$(REPRO_EXP) --out $(REPRO_OUT)

format: ## clang-format every C++ source
	clang-format -i $$(git ls-files '*.cpp' '*.hpp')

# The experiment-key reference (in docs/user-guide.md) and the JSON Schema of experiment
# files (experiments/experiment.schema.json), generated from the schema in pipeline/; a test
# fails when the checked-in copies differ from what the build generates.
docs-reference: $(BUILD)/CMakeCache.txt ## regenerate the experiment-key reference and JSON Schema
	cmake --build $(BUILD) --target dem-config -j $(JOBS)
	scripts/generate-docs-reference $(BIN)

clean: ## remove the build folders (not runs/)
	rm -rf $(BUILD) $(BUILD)-sanitize
