# Quick start: `make run` serves the app, `make test` runs ruff, mypy and the whole suite,
# `make test-fast` the inner loop (no browser, no PostgreSQL, nothing slow); all set up
# .venv first. docs/testing.md says what each runs.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
AXE := node_modules/axe-core/axe.min.js
HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: install test test-fast coverage lint bench clean run lock demo-golden

# exactly the locked versions (hash-checked), then the project itself without its deps;
# --no-compile: byte-code is written on first import instead, for the modules used (pip
# compiling every module of every package, plotly's thousands among them, was 44 of its
# 70 CPU seconds)
$(STAMP): pyproject.toml requirements-dev.lock
	$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11+ needed"'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --no-compile -r requirements-dev.lock
	$(BIN)/python -m pip install --quiet --no-compile --no-deps -e .
	touch $(STAMP)

# after editing the dependencies in pyproject.toml: re-pin both lock files (uv, dev extra)
UV_COMPILE = $(BIN)/uv pip compile pyproject.toml --python-version 3.11 --generate-hashes \
	--no-emit-index-url --quiet
lock: $(STAMP)
	$(UV_COMPILE) -o requirements.lock
	$(UV_COMPILE) --extra dev -o requirements-dev.lock

# test-only: axe-core for the browser tests' accessibility checks, from the npm registry
$(AXE): package.json package-lock.json
	npm ci --no-audit --no-fund --silent
	touch $(AXE)

install: $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy app
	$(BIN)/lint-imports

# the whole suite on both cores (pytest-xdist; at most 2 workers: the machines it runs on
# have 2 cores); --dist loadgroup keeps an xdist_group on one worker (the API flagship's
# module fixtures are made once); the 15 slowest tests are listed at the end, to keep an
# eye on the suite's time budget. PYTEST_ARGS adds options (e.g. -x).
WORKERS ?= 2
# the suite starts a hundred-odd Python processes (servers, workers, the CLI): with
# byte-code written once each start imports app/ 0.2 s sooner (a shell may have turned
# writing it off)
unexport PYTHONDONTWRITEBYTECODE
PYTEST = $(BIN)/python -m pytest -n $(WORKERS) --dist loadgroup --durations=15 $(PYTEST_ARGS)
# pytest exits 5 when it collects no test: that is a failure here, not a pass
NO_TESTS = rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest ran no tests" >&2; exit 1; fi; exit $$rc

test: lint $(AXE)
	$(PYTEST); $(NO_TESTS)

# the inner loop: no browser, no PostgreSQL, nothing slow (about 2 minutes)
test-fast: $(STAMP)
	$(PYTEST) -m "not browser and not postgres and not slow"; $(NO_TESTS)

# line coverage of app/ by the whole suite (the browser tests' server runs in a
# subprocess, which is not measured)
coverage: $(STAMP) $(AXE)
	$(PYTEST) --cov=app --cov-report=term --cov-report=html:test-artifacts/coverage; $(NO_TESTS)

# the demo history's golden file (app/services/data/demo_history.zip), recomputed: run it
# after changing what the demo computes (tests/services/test_demo.py says when)
demo-golden: $(STAMP)
	$(BIN)/python -m app.services.demo

bench: $(STAMP)
	$(BIN)/python bench/bench_core.py
	$(BIN)/python bench/bench_service.py
	$(BIN)/python bench/bench_identify.py
	$(BIN)/python bench/bench_operating.py
	$(BIN)/python bench/bench_cli.py
	$(BIN)/python bench/bench_page.py
	$(BIN)/python bench/bench_charts.py
	$(BIN)/python bench/bench_blas.py
	$(BIN)/python bench/bench_capacity.py
	$(BIN)/python bench/bench_campaign.py --uploads --outside
	$(BIN)/python bench/bench_limits.py
	$(BIN)/python bench/bench_measure.py
	$(BIN)/python bench/bench_jobs.py
	$(BIN)/python bench/bench_flagship.py
	$(BIN)/python bench/bench_start.py
	$(BIN)/python bench/bench_throughput.py
	$(BIN)/python bench/bench_scale.py
	$(BIN)/python bench/bench_running.py
	$(BIN)/python bench/bench_design.py
	$(BIN)/python bench/bench_history.py
	$(BIN)/python bench/conditioning_validation.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis

# serves on http://127.0.0.1:8000; the app migrates the database and seeds FD-3 at start;
# on the first start (no API key yet) it prints a one-time sign-in link. No Server header
# (--no-server-header); the access log shows every key=… as key=[redacted] (app/logs.py)
run: $(STAMP)
	PUBLIC_URL=http://$(HOST):$(PORT) $(BIN)/uvicorn app.main:app --host $(HOST) --port $(PORT) \
		--no-server-header
