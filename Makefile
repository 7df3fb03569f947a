# One virtual environment in the checkout; every target sets it up first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup run emulate study test test-all docs bench report validate clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV) || { $(PYTHON) -m pip install --quiet --user virtualenv && $(PYTHON) -m virtualenv $(VENV); }
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

## The main job on the embedded default data: the season study (Seoul TMYx, July-August),
## every operating day planned conventionally and in the fixed, shaping and robust modes.
run: $(STAMP)
	$(BIN)/tescharge season --weather seoul-tmyx --out results/season

## The conventional emulated season alone (the BAS data the submodels are calibrated on).
emulate: $(STAMP)
	$(BIN)/tescharge emulate --weather seoul-tmyx --start 2025-07-01 --end 2025-08-31 \
		--charge-setpoint 6 --seed 0 --out results/emulation/seoul_tmyx_jul_aug.parquet

## One study by name (season, closed_loop, sensitivity, solver_benchmark, submodel_validation).
study: $(STAMP)
	$(BIN)/tescharge study $(STUDY)

## Lint (the rule set is in pyproject.toml), then the test suite (quick path; the slow marker
## holds the season-long checks).
test: $(STAMP)
	$(BIN)/python -m ruff check tescharge tests experiments benchmarks examples
	$(BIN)/python -m pytest -q
	$(MAKE) --no-print-directory docs

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m "slow or not slow"

## The API reference from the docstrings, warnings as errors: docs/_build/html/index.html. The module
## pages are generated afresh each time (docs/_autosummary), so a new or removed module needs no edit.
docs: $(STAMP)
	rm -rf docs/_autosummary
	$(BIN)/sphinx-build -E -W --keep-going -q -b html docs docs/_build/html

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_emulator.py
	$(BIN)/python benchmarks/bench_surrogates.py
	$(BIN)/python benchmarks/bench_nlp_lessons.py
	$(BIN)/python experiments/solver_speed.py

report: $(STAMP)
	$(BIN)/python experiments/emulator_report.py

validate: $(STAMP)
	$(BIN)/python experiments/submodel_validation.py

clean:
	rm -rf $(VENV) results .pytest_cache build *.egg-info docs/_build docs/_autosummary
