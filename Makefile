# RoboFlow: `make demo` and `make test` set everything up in .venv and work on a
# fresh machine. Installing is idempotent: a stamp file records that .venv
# matches pyproject.toml, so a second run starts at once.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.roboflow-installed
PYTEST_ARGS ?=

WEB_STAMP := web/node_modules/.roboflow-installed
EDITOR := web/dist/index.html
CHROMIUM ?= /usr/bin/chromium
WEB_SOURCES := $(wildcard web/src/* web/src/*/*) web/index.html web/vite.config.ts web/tsconfig.json

.PHONY: demo test test-all evaluation robustness lint bench bench-fuzz setup editor browser clean screenshots api-types

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

$(WEB_STAMP): web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund
	@touch $(WEB_STAMP)

$(EDITOR): $(WEB_STAMP) $(WEB_SOURCES)
	cd web && npx tsc --noEmit && npx vite build --logLevel warn

## editor: build the browser editor into web/dist (served by roboflow serve)
editor: $(EDITOR)

## api-types: re-make the editor's API types (web/src/api.gen.ts) from the server's OpenAPI
api-types: setup
	$(PY) scripts/api_types.py

## browser: Debian's Chromium for the browser tests (installed when missing)
browser:
	@test -x $(CHROMIUM) || { echo "installing Debian's chromium for the browser tests"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; }

setup: $(STAMP) $(EDITOR)

## demo: check the sample program, run it headlessly on the simulated PR2, then serve
## the editor and the programs on http://127.0.0.1:8000 (the default scene: blocks)
demo: setup
	$(VENV)/bin/roboflow check programs/blocks_into_box.json --library programs/library
	$(VENV)/bin/roboflow run programs/blocks_into_box.json --world sim --scene blocks --seed 1
	$(VENV)/bin/roboflow serve --host 127.0.0.1 --port 8000 --programs programs --scene blocks

## test: every test: the linters (ruff, mypy --strict over roboflow, ESLint with React's
## rules of hooks over the editor), the editor's API types against the server's
## OpenAPI, the editor's unit tests, then the Python, server and browser tests (the ten
## slowest named at the end, to keep the whole under about 20 minutes)
test: setup browser
	$(VENV)/bin/ruff check roboflow tests bench scripts
	$(VENV)/bin/mypy roboflow
	cd web && npx eslint src --max-warnings 0
	$(PY) scripts/api_types.py --check
	cd web && npx vitest run
	ROBOFLOW_CHROMIUM=$(CHROMIUM) $(PY) -m pytest --durations=10 $(PYTEST_ARGS)

## test-all: every test, and the sample programs over sweeps of seeds of their scenes
test-all: setup browser
	cd web && npx vitest run
	ROBOFLOW_CHROMIUM=$(CHROMIUM) ROBOFLOW_SCHEMATHESIS_EXAMPLES=200 \
	  $(PY) -m pytest --all-scenarios $(PYTEST_ARGS)

## screenshots: re-make the screenshots in docs/screenshots from the browser tests (the
## tests themselves write theirs outside the tree)
screenshots: setup browser
	ROBOFLOW_CHROMIUM=$(CHROMIUM) ROBOFLOW_SCREENSHOTS=docs/screenshots $(PY) -m pytest tests/test_editor_e2e.py

## robustness: every sample program over seeds 0-49 of its scenes: docs/robustness.md, build/robustness.html
robustness: setup
	$(PY) scripts/robustness.py --html build/robustness.html

## evaluation: reproduce the table of docs/evaluation.md (every program, every scenario)
evaluation: setup
	$(PY) scripts/evaluation_table.py

## lint: ruff over the code, mypy (strict) over the whole package, ESLint over the editor
lint: setup
	$(VENV)/bin/ruff check roboflow tests bench scripts
	$(VENV)/bin/mypy roboflow
	cd web && npx eslint src --max-warnings 0

## bench: the benchmarks under bench/
bench: setup browser
	$(PY) bench/interpreter.py
	$(PY) bench/sim.py
	$(PY) bench/perception.py
	$(PY) bench/server.py
	$(PY) bench/hardening.py
	$(PY) bench/eval.py
	$(PY) bench/verify.py
	ROBOFLOW_CHROMIUM=$(CHROMIUM) $(PY) bench/editor.py

## bench-fuzz: runs fuzz needs to find a failure, against random search (10-20 min)
bench-fuzz: setup
	$(PY) bench/fuzz.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis web/node_modules web/dist
