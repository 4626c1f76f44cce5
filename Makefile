# flexfin: set-up, run, test, docs and benchmark targets.
# Needs only python3 (with pip) and the network to PyPI: every dependency
# comes as a wheel (numba compiles the kernels itself, no C compiler), into
# .venv, which is (re)built when pyproject.toml changes.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.flexfin-installed

.PHONY: all install run test test-all docs bench clean clean-cache

all: test

install: $(STAMP)

# Some distributions ship python3 without ensurepip; then make the venv
# without pip and let the system pip (>= 22.3, --python) put pip into it.
$(BIN)/python:
	$(PYTHON) -m venv $(VENV) || { rm -rf $(VENV) && \
	  $(PYTHON) -m venv --without-pip $(VENV) && \
	  $(PYTHON) -m pip --python $(BIN)/python install pip; }

# The stamp records an install against the current pyproject.toml.
# `flexfin warmup` compiles numba's kernels for the examples once, here,
# so that the first run starts at once (a warm cache takes a few seconds).
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test,docs,cluster]'
	$(BIN)/flexfin warmup
	touch $@

run: $(STAMP)
	$(BIN)/flexfin run examples/baseline.toml -o out/baseline.nc --figure out/baseline.png

# One test process per core (pytest-xdist): the suite's runs are independent;
# the tests of one xdist_group share a worker (--dist loadgroup).
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadgroup

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadgroup -m ""

# The documentation site, into site/ (tests/unit/test_docs.py builds it too).
docs: $(STAMP)
	$(BIN)/mkdocs build --strict

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_solver.py

clean: clean-cache
	rm -rf $(VENV) out build dist site src/*.egg-info .pytest_cache

# numba's cache (src/flexfin/**/__pycache__/*.nbi, *.nbc) is invalidated per
# source file; flexfin drops it itself when any kernel module changes
# (src/flexfin/jit_cache.py), and this drops it by hand.
clean-cache:
	find src -name '*.nbi' -delete
	find src -name '*.nbc' -delete
