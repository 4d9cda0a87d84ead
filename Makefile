# Roller field-test pipeline. `make help` lists the targets.
.DEFAULT_GOAL := help
SHELL := /bin/bash

PYTHON_BOOT ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DATA ?= data_samples
OUT ?= results
WORKERS ?= 1
# The fits solve many tiny systems; a multithreaded BLAS only spins on them.
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

help: ## List the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  \033[36m%-12s\033[0m %s\n", $$1, $$2}' $(MAKEFILE_LIST)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[dev]"
	@touch $(STAMP)

install: $(STAMP) ## Create .venv and install the pinned dependencies (idempotent)

test: $(STAMP) ## Run the whole test suite, notebooks included
	$(PY) -m pytest -q

lint: $(STAMP) ## Static checks (ruff)
	$(PY) -m ruff check pipeline tests

notebooks: $(STAMP) ## Execute every notebook in place-free mode (nbclient)
	$(PY) -m pytest -q tests/test_notebooks.py

samples: $(STAMP) ## Regenerate data_samples/ bit for bit from fixed seeds
	$(PY) -m pipeline.simulate.samples $(DATA)

docs: $(STAMP) ## Regenerate docs/outputs.md from the column table (pipeline/outputs/columns.py)
	$(PY) -m pipeline.outputs.columns --write docs/outputs.md

analyze: $(STAMP) ## Analyze DATA (default data_samples) into OUT (default results)
	$(PY) -m pipeline analyze $(DATA) --out $(OUT) --workers $(WORKERS)

view: $(STAMP) ## Open the Rerun viewer on OUT/*.rrd
	$(VENV)/bin/rerun $(OUT)/*.rrd

view-web: $(STAMP) ## Serve the Rerun web viewer on 127.0.0.1 only
	$(VENV)/bin/rerun --serve-web --bind 127.0.0.1 --web-viewer-port 9090 $(OUT)/*.rrd

bench: $(STAMP) ## Throughput and memory benchmarks into benchmarks/RESULTS.md
	$(PY) -m benchmarks.run

FUZZ_SECONDS ?= 600
FUZZ_TARGETS := mcap csv machine_toml speed_values accel_values

fuzz: $(STAMP) ## Fuzz each reader with atheris for FUZZ_SECONDS s each (default 600; not in CI)
	$(PY) -m pip install -q -e ".[dev,fuzz]"
	@for t in $(FUZZ_TARGETS); do \
		echo "== fuzz_$$t: $(FUZZ_SECONDS) s"; \
		nice $(PY) tests/fuzz/fuzz_$$t.py -max_total_time=$(FUZZ_SECONDS) || exit 1; \
	done

clean: ## Remove results and caches (not the venv)
	rm -rf $(OUT) .pytest_cache .ruff_cache

.PHONY: help install test lint notebooks samples docs analyze view view-web bench fuzz clean
