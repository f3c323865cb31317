# The two commands of the README quick start are `make run` and `make test`; both bootstrap
# .venv with the standard venv module first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: run demo test lint typecheck bench clean clean-cache

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

## run: the ground-control service on http://127.0.0.1:8000 (data in ./data, demos preloaded)
run: $(STAMP)
	$(BIN)/gpso serve --data-dir data

## demo: plan the bundled demo (synthetic terrain) and write its plan and picture to $(OUT)/
demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/gpso plan demo-terrain --preset quick --out $(OUT)/demo-plan.json --plot $(OUT)/demo-plan.png

## test: lint, type-check and run the whole suite
test: lint typecheck
	$(BIN)/pytest

lint: $(STAMP)
	$(BIN)/ruff check backend tests
	$(BIN)/ruff format --check backend tests

typecheck: $(STAMP)
	$(BIN)/mypy

## bench: the paper-scale benchmarks; writes docs/benchmarks.md
bench: $(STAMP)
	$(BIN)/gpso bench --out docs/benchmarks.md

clean-cache:
	find backend -name "*.nbi" -delete -o -name "*.nbc" -delete

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache test-output
