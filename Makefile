# Roller field-test pipeline. `make help` lists the targets.
.DEFAULT_GOAL := help
SHELL := /bin/bash

PYTHON_BOOT ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DATA ?= data_samples
OUT ?= results
WORKERS ?=
# Ports of `make view-web`: the web viewer's page and the viewer's data (gRPC)
# port, Rerun's default 9876; change them when another viewer holds them.
VIEWER_WEB_PORT ?= 9090
VIEWER_PORT ?= 9876
# The browser behind `make report-example` (headless screenshot of report.html).
CHROMIUM ?= chromium
# The fits solve many tiny systems; a multithreaded BLAS only spins on them.
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

help: ## List the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  \033[36m%-12s\033[0m %s\n", $$1, $$2}' $(MAKEFILE_LIST)

$(STAMP): pyproject.toml
	@echo "== setting up $(VENV): the pinned dependencies, about 600 MB with Rerun's viewer;"
	@echo "   a few minutes the first time, nothing on later runs"
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	@echo "== upgrading pip"
	@$(PY) -m pip install -q --upgrade pip
	@echo "== installing the pipeline and its pinned dependencies (one line per package)"
	@$(PY) -m pip install --progress-bar off -e ".[dev]" | grep -E "^(Collecting|Successfully)" || true
	@$(PY) -c "import pipeline" || { echo "install failed: see the pip output above"; exit 1; }
	@touch $(STAMP)
	@echo "== $(VENV) ready"

install: $(STAMP) ## Create .venv and install the pinned dependencies (idempotent)

test: $(STAMP) ## Run the whole test suite, notebooks included
	$(PY) -m pytest -q

lint: $(STAMP) ## Static checks (ruff)
	$(PY) -m ruff check pipeline tests

notebooks: $(STAMP) ## Execute every notebook in place-free mode (nbclient)
	$(PY) -m pytest -q tests/test_notebooks.py

samples: $(STAMP) ## Regenerate data_samples/ bit for bit from fixed seeds
	$(PY) -m pipeline.simulate.samples $(DATA)

docs: $(STAMP) ## Regenerate docs/outputs.md from the column table (pipeline/outputs/tables/columns.py)
	$(PY) -m pipeline.outputs.tables.columns --write docs/outputs.md

analyze: $(STAMP) ## Analyze DATA (default data_samples) into OUT (default results)
	$(PY) -m pipeline analyze $(DATA) --out $(OUT) $(if $(WORKERS),--workers $(WORKERS))

# The `rerun` command is a Python wrapper that starts the real viewer as its
# child: each viewer runs in its own process group (set -m), and leaving the
# target (Ctrl-C, an error, a kill) stops that whole group, so no viewer is left
# holding the ports.
define run_viewer
	@set -m; $(1) & pid=$$!; \
	trap 'kill -TERM -- -$$pid 2>/dev/null; wait $$pid 2>/dev/null' INT TERM EXIT; \
	wait $$pid
endef

view: $(STAMP) ## Open the Rerun viewer on OUT/*.rrd (one recording per log)
	@echo "opening $(OUT)/*.rrd in the Rerun viewer; close it or Ctrl-C to stop"
	$(call run_viewer,$(VENV)/bin/rerun $(OUT)/*.rrd)

view-web: $(STAMP) ## Serve the web viewer on 127.0.0.1:VIEWER_WEB_PORT (data on VIEWER_PORT)
	@echo "web viewer: http://127.0.0.1:$(VIEWER_WEB_PORT) (data on port $(VIEWER_PORT)); Ctrl-C stops it"
	$(call run_viewer,$(VENV)/bin/rerun --serve-web --bind 127.0.0.1 \
		--web-viewer-port $(VIEWER_WEB_PORT) --port $(VIEWER_PORT) $(OUT)/*.rrd)

report-example: analyze ## Regenerate docs/report_example.png from OUT/report.html (needs chromium)
	@command -v $(CHROMIUM) >/dev/null || { echo "$(CHROMIUM) not found: install it or set CHROMIUM=..."; exit 1; }
	@tmp=$$(mktemp -d) && \
	$(CHROMIUM) --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1250,1650 \
		--screenshot=$$tmp/report.png "file://$(abspath $(OUT))/report.html" >/dev/null 2>&1 && \
	mv $$tmp/report.png docs/report_example.png && rmdir $$tmp && \
	echo "docs/report_example.png: the top of $(OUT)/report.html"

bench: $(STAMP) ## Throughput and memory benchmarks into benchmarks/RESULTS.md
	$(PY) -m benchmarks.run

bench-season: $(STAMP) ## A season's site store (1000 hours, ~2.5 GB, cached) queried for a lot's statistics
	$(PY) -m benchmarks.season

bench-thresholds: $(STAMP) ## The fit's thresholds in and out of sample into benchmarks/thresholds.md (logs cached)
	$(PY) -m benchmarks.thresholds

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

.PHONY: help install test lint notebooks samples docs analyze view view-web report-example bench bench-season bench-thresholds \
	fuzz clean
