# RoboFlow: `make demo` and `make test` set everything up in .venv and work on a
# fresh machine. Installing is idempotent: a stamp file records that .venv
# matches pyproject.toml, so a second run starts at once.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.roboflow-installed
PYTEST_ARGS ?=

.PHONY: demo test test-all lint bench setup clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

setup: $(STAMP)

## demo: check the sample programs, run one headlessly on the simulated PR2, then
## serve them on http://127.0.0.1:8000 (the default scene: blocks)
demo: setup
	$(VENV)/bin/roboflow check programs/blocks_into_box.json --library programs/library
	$(VENV)/bin/roboflow run programs/blocks_into_box.json --world sim --scene blocks --seed 1
	$(VENV)/bin/roboflow serve --host 127.0.0.1 --port 8000 --programs programs --scene blocks

## test: every test
test: setup
	$(PY) -m pytest $(PYTEST_ARGS)

test-all: test

## lint: ruff over the code, mypy (strict) over the language core
lint: setup
	$(VENV)/bin/ruff check roboflow tests bench
	$(VENV)/bin/mypy roboflow/lang

## bench: the benchmarks under bench/
bench: setup
	$(PY) bench/interpreter.py
	$(PY) bench/sim.py
	$(PY) bench/server.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis
