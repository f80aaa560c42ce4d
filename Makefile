# Every target installs what it needs into .venv first: a fresh clone needs only Python 3.11.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test test-all test-unit test-physics test-e2e reproduce lint bench clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[all,dev]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -m "not slow" -n 2 --dist loadgroup -q

test-all: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q

# Subsets by marker (pyproject.toml): the quick loop, the physics checks, the end-to-end runs.
test-unit: $(STAMP)
	$(BIN)/python -m pytest -m "not slow and not e2e and not physics" -n 2 --dist loadgroup -q

test-physics: $(STAMP)
	$(BIN)/python -m pytest -m physics -n 2 --dist loadgroup -q

test-e2e: $(STAMP)
	$(BIN)/python -m pytest -m e2e -n 2 --dist loadgroup -q

# `make reproduce FORCE=1` replaces an earlier completed run in runs/paper.
reproduce: $(STAMP)
	$(BIN)/spurgear reproduce $(if $(FORCE),--force)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_reproduce.py
	$(BIN)/python benchmarks/bench_env.py
	$(BIN)/python benchmarks/bench_mesh_stiffness.py
	$(BIN)/python benchmarks/bench_render.py
	$(BIN)/python benchmarks/bench_sweep.py
	$(BIN)/python benchmarks/bench_contact.py

clean:
	rm -rf $(VENV) .pytest_cache
