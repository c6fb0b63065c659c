# `make run` and `make test` create the environment themselves (.venv, PyPI only).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export OMP_NUM_THREADS=1
export OPENBLAS_NUM_THREADS=1
export MKL_NUM_THREADS=1
export MPLBACKEND=Agg

.PHONY: run test test-all bench env docs clean bytecode

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

env: $(STAMP)

# the package's bytecode, so that every command starts without recompiling it (where
# PYTHONDONTWRITEBYTECODE is set, Python reads __pycache__ but never writes it)
bytecode: $(STAMP)
	@$(BIN)/python -m compileall -q src

run: $(STAMP) bytecode
	$(BIN)/shellfriction paper --out results

test: $(STAMP) bytecode
	$(BIN)/python -m pytest -q

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ""

docs: $(STAMP)
	$(BIN)/python -m sphinx -E -W --keep-going -q -b html docs/site docs/site/_build/html
	@echo "the site: docs/site/_build/html/index.html"

bench: $(STAMP) bytecode
	$(BIN)/python benchmarks/run.py
	$(BIN)/python benchmarks/startup.py

clean:
	rm -rf $(VENV) results build *.egg-info src/*.egg-info docs/site/_build tutorial-out
