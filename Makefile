# railquake: the README's two commands are `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
STAMP_TEST := $(VENV)/.installed-test

.PHONY: demo test lint bench clean install reproduce

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

$(STAMP_TEST): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@ $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	bash scripts/demo.sh

lint: $(STAMP_TEST)
	$(BIN)/ruff check railquake_cli tests research
	$(BIN)/ruff format --check railquake_cli tests research
	$(BIN)/mypy

test: $(STAMP_TEST)
	$(MAKE) lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/rq bench

# the reference study in period slices, resumable (docs/reproduction.md; hours on 2 cores)
reproduce: $(STAMP)
	bash scripts/reproduce.sh

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache
