# One-command set-up: every target that runs code first brings .venv/ up to
# date with requirements.lock (a quick no-op when it already is).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CORES  ?= 2
# Snakemake's scheduler stats every input of every ready job before each
# choice; with hundreds of ready jobs that took most of a core
# (tests/benchmarks/RESULTS.md, "Claims like for like"): it looks at 16 of
# them, chosen at random, and picks greedily (no ILP model to build).
SCHEDULER := --scheduler greedy --scheduler-subsample 16
SNAKEMAKE := $(BIN)/snakemake --cores $(CORES) --show-failed-logs --rerun-incomplete --quiet rules $(SCHEDULER)
CI_CONFIG := --configfile pipelines/config.ci.yaml --replace-workflow-config
CI_METRICS := results/ci/report/metrics.json
BASELINE := reports/baseline/metrics.json

.PHONY: help env test test-fast reproduce sensitivity export ci-report report-diff baseline download lint format docs lock \
	unlock clean snakemake-report browser-check

help:
	@echo "make reproduce  - set up .venv and run the default reproduction (results/)"
	@echo "make test       - set up .venv and run the test suite"
	@echo "make test-fast  - the tests not marked slow, two at a time (about 1.5 minutes)"
	@echo "make sensitivity - the sensitivity study of the headline claim (results/sensitivity/)"
	@echo "make export    - every configured dataset realisation as a ROS 2 bag, CARMEN logs, TUM files"
	@echo "make ci-report  - run the small CI matrix into results/ci/"
	@echo "make report-diff - compare the CI report with reports/baseline/metrics.json"
	@echo "make baseline   - re-record the baseline from a fresh CI report"
	@echo "make download   - fetch missing real data sets into the data root (needs network)"
	@echo "make unlock     - release Snakemake's lock after a hard kill (refused while a run or a job holds results/)"
	@echo "make lint       - ruff (lint and format check), mypy, snakefmt --check, snakemake --lint"
	@echo "make format     - ruff format and snakefmt: rewrite the code as make lint expects"
	@echo "make docs       - rewrite docs/architecture.md from the code (a test fails when it is stale)"
	@echo "make snakemake-report - Snakemake's own report of the CI run (results/ci/snakemake_report.html)"
	@echo "make browser-check - the CI report in headless Chromium, screenshot beside it"
	@echo "make lock       - re-pin requirements.lock from the current .venv"
	@echo "make slurm-test - the CI matrix on a one-node Slurm cluster (root, apt-get), compared with a local run"
	@echo "make full-report / full-report-slurm - the full matrix (pipelines/config.full.yaml), locally / on Slurm"
	@echo "make bench-merge - the merge-decision benchmark (results/bench/merge_decisions.md, ROC figure)"
	@echo "make bench-gmapping GMAPPING=DIR - the RBPF engine against GMapping built from an openslam_gmapping checkout"

env: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else "Python 3.11 is required, found " + sys.version.split()[0] + " (set PYTHON=python3.11)")'
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --disable-pip-version-check --quiet -r requirements.lock
	$(BIN)/python -m pip install --disable-pip-version-check --quiet --no-deps --no-build-isolation -e .
	@touch $@

test: $(STAMP)
	$(BIN)/python -m pytest -q

# the tests not marked slow (over 10 s each), two at a time (pytest-xdist): a quick check while working
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" -n 2

# narrows the default matrix (docs/workflow.md, "Narrowing the matrix"), each a comma- or space-separated list:
# make reproduce DATASETS=aces METHODS=hybrid,howard SEEDS=1,2 [CLAIM_SEEDS=1,2,3]
comma := ,
empty :=
space := $(empty) $(empty)
matrix = $(if $(strip $(2)),'$(1)=$(subst $(space),$(comma),$(strip $(2)))')
MATRIX := $(strip $(call matrix,datasets,$(DATASETS)) $(call matrix,methods,$(METHODS)) \
	$(call matrix,seeds,$(SEEDS)) $(call matrix,claim_seeds,$(CLAIM_SEEDS)))

reproduce: $(STAMP)
	$(SNAKEMAKE) $(if $(MATRIX),--config $(MATRIX))

# its own report (results/sensitivity/report/); the default one shows its figure once it exists
sensitivity: $(STAMP)
	$(SNAKEMAKE) --configfile pipelines/config.sensitivity.yaml --replace-workflow-config

# every configured dataset realisation as a ROS 2 bag, CARMEN logs and TUM ground truth
# (results/export/<dataset>/r<k>/; docs/external.md, "Evaluating your own SLAM system"); narrows as reproduce
export: $(STAMP)
	$(SNAKEMAKE) export_all $(if $(MATRIX),--config $(MATRIX))

ci-report: $(STAMP)
	$(SNAKEMAKE) $(CI_CONFIG)

report-diff: $(STAMP)
	$(BIN)/python -m mrslam.pipelines.cli diff --baseline $(BASELINE) $(CI_METRICS)

baseline: ci-report
	mkdir -p $(dir $(BASELINE))
	cp $(CI_METRICS) $(BASELINE)

# --unlock removes the Snakemake locks of every run in this folder: refuse while a live run, or a job
# a killed run left running, holds a results folder (pipelines/results_lock.py); RESULTS="dir ..."
# checks those instead of the configured ones
unlock: $(STAMP)
	@$(BIN)/python -m mrslam.pipelines.results_lock check $(RESULTS)
	$(BIN)/snakemake --unlock

download: $(STAMP)
	$(BIN)/python -m mrslam.pipelines.cli download

lint: $(STAMP)
	.ci/lint

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/snakefmt Snakefile pipelines/*.smk

# docs/architecture.md from the code (pipelines/architecture.py); a test fails when it is stale
docs: $(STAMP)
	$(BIN)/python -m mrslam.pipelines.architecture

# Snakemake's own report of the CI run (after make ci-report): the report page, its tables and figures by category
snakemake-report: $(STAMP)
	$(BIN)/snakemake $(CI_CONFIG) --report results/ci/snakemake_report.html

# the CI report in headless Chromium (installs chromium with apt-get as root); screenshot results/ci/report/report.png
browser-check: $(STAMP)
	$(BIN)/python tests/browser/check_report.py results/ci/report/report.html

lock: $(STAMP)
	@{ echo "# Pinned environment of mrslam-eval (Python 3.11). Regenerate with: make lock"; \
	   echo "# Installed into .venv/ by 'make test' / 'make reproduce'."; \
	   $(BIN)/python -m pip freeze --all --exclude-editable | grep -v '^-e'; } > requirements.lock.new
	mv requirements.lock.new requirements.lock

clean:
	rm -rf results .snakemake

# --- cluster runs (pipelines/profiles/, tests/cluster/) ---
FULL_CONFIG := --configfile pipelines/config.full.yaml --replace-workflow-config

.PHONY: slurm-test full-report full-report-slurm bench-summary bench-merge bench-gmapping

slurm-test: $(STAMP)
	bash tests/cluster/slurm_test.sh

full-report: $(STAMP)
	$(BIN)/snakemake --profile pipelines/profiles/local $(FULL_CONFIG)

full-report-slurm: $(STAMP)
	$(BIN)/snakemake --profile pipelines/profiles/slurm $(FULL_CONFIG)

bench-summary: $(STAMP)
	$(BIN)/python tests/cluster/bench_summary.py $(or $(RESULTS),results/ci)

# --- benchmarks (tests/benchmarks/, figures in tests/benchmarks/RESULTS.md) ---
BENCH := results/bench

# every relativePose decision on filter-built maps, and the merges the hybrid commits (SEEDS="1,2")
bench-merge: $(STAMP)
	$(BIN)/python tests/benchmarks/bench_merge_decisions.py run --jobs $(CORES) --seeds $(or $(SEEDS),1,2) \
		--out $(BENCH)/merge_decisions.jsonl
	$(BIN)/python tests/benchmarks/bench_merge_decisions.py table $(BENCH)/merge_decisions.jsonl \
		--figure $(BENCH)/merge_roc.png > $(BENCH)/merge_decisions.md
	@cat $(BENCH)/merge_decisions.md

# the engine against GMapping on the same inputs (about an hour; RUNS="intel:10-29,fr079:10-19,csail:10-19")
bench-gmapping: $(STAMP)
	@test -n "$(GMAPPING)" || { echo "error: GMAPPING=DIR, a checkout of github.com/ros-perception/openslam_gmapping"; exit 2; }
	mkdir -p $(BENCH)
	$(BIN)/python tests/benchmarks/bench_gmapping.py --gmapping $(GMAPPING) $(if $(RUNS),--runs $(RUNS)) \
		| tee $(BENCH)/gmapping.md
