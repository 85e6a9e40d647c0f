# `make demo` runs the main job, `make test` the lint, type check and tests.
# Both create the virtual environment from pyproject.toml when it is missing or stale.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test bench maps clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m sim demo

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m sim bench --json renders/bench.json
	$(PY) -m sim sweep scenario2 --bench
	$(PY) -m sim sweep scenario2 --avoidance clearance --mode dynamic --grid 50 --bench

# Physics maps: every cell of a 50 x 50 map of Scenario 2 as a 40 s MuJoCo run, both
# variants (a few minutes on 2 cores), beside the kinematic map of the same cells.
maps: $(STAMP)
	$(PY) -m sim sweep scenario2 --mode dynamic --grid 50
	$(PY) -m sim sweep scenario2 --mode dynamic --grid 50 --avoidance clearance

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache *.egg-info
