# The two commands of the README quick start are `make run` and `make test`; both bootstrap
# .venv with the standard venv module first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

NPM ?= npm
DIST := frontend/dist/index.html
MODULES := frontend/node_modules/.package-lock.json

.PHONY: help run demo check test system-deps lint typecheck bench clean clean-cache frontend \
	frontend-test frontend-lint

## help: this list
help:
	@grep -E '^## ' $(MAKEFILE_LIST) | sed 's/^## /  /'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# The web client: npm installs the locked packages once; Vite rebuilds the bundle when a source
# changes. The service serves frontend/dist at /.
$(MODULES): frontend/package.json frontend/package-lock.json
	cd frontend && $(NPM) ci --no-audit --no-fund --loglevel=error
	touch $(MODULES)

$(DIST): $(MODULES) frontend/index.html frontend/vite.config.js $(wildcard frontend/src/*)
	cd frontend && $(NPM) run --silent build

## frontend: build the web client into frontend/dist
frontend: $(DIST)

## run: the web client, the REST API and the 3-D view on http://127.0.0.1:8000
run: $(STAMP) $(DIST)
	$(BIN)/gpso serve --data-dir data

## demo: plan the bundled demo (synthetic terrain) and write its plan and picture to $(OUT)/
demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/gpso plan demo-terrain --preset quick --out $(OUT)/demo-plan.json --plot $(OUT)/demo-plan.png

## test: system packages if missing, lint, types, the web client's lint and unit tests, and the
##       whole suite (browser, PostgreSQL, MAVSDK vehicles, Octave reference included)
test: system-deps
	$(MAKE) lint typecheck frontend-lint frontend-test $(DIST)
	HYPOTHESIS_PROFILE=ci $(BIN)/pytest -n 2 --dist loadfile

## check: the fast tier (under a minute): lint, types, the import contract, the web client's
##        lint and unit tests, the unit tests, the API's routes in-process; no browser, no
##        PostgreSQL, no servers or vehicles (pytest markers in tests/conftest.py)
check: lint typecheck frontend-lint frontend-test
	$(BIN)/pytest -m "not integration and not browser and not postgres and not slow" -q

## system-deps: install the Debian packages the suite needs (as root), or name the command
system-deps:
	.ci/system-deps

frontend-test: $(MODULES)
	cd frontend && $(NPM) test --silent

frontend-lint: $(MODULES)
	cd frontend && $(NPM) run --silent lint

## lint: ruff (lint and format) over the Python, and the layers' import contract
lint: $(STAMP)
	$(BIN)/ruff check backend tests
	$(BIN)/ruff format --check backend tests
	$(BIN)/lint-imports --no-cache

## typecheck: mypy over the package and the tests
typecheck: $(STAMP)
	$(BIN)/mypy

## bench: the paper-scale benchmarks; writes docs/benchmarks.md
bench: $(STAMP)
	$(BIN)/gpso bench --out docs/benchmarks.md

## clean-cache: drop numba's compiled kernels (they recompile at next use)
clean-cache:
	find backend -name "*.nbi" -delete -o -name "*.nbc" -delete

## clean: remove .venv, builds and caches
clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache test-output frontend/dist \
		frontend/node_modules
