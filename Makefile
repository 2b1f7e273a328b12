# Two entry points, both self-contained on a fresh clone with only Python and make:
#   make run   -- create .venv, install granflow, run the default sweep into outputs/
#   make test  -- create .venv, install granflow with its test extras, run the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup run test test-all bench clean

# PYTHONWARNINGS=ignore on the install: setuptools' notices to packagers (an editable
# install's caveats) are not for someone running a sweep; errors still show.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	PYTHONWARNINGS=ignore $(BIN)/python -m pip install --quiet -e '.[test]'
	# compile the fast solver's kernels into numba's cache now (12-16 s in two processes, once)
	$(BIN)/python -m granflow_cli.bvp.warm
	touch $(STAMP)

setup: $(STAMP)

run: setup
	$(BIN)/granflow sweep configs/default.toml --overwrite

test: setup
	$(BIN)/python -m pytest -m "not slow"

test-all: setup
	$(BIN)/python -m pytest

bench: setup
	$(BIN)/granflow bench

clean:
	rm -rf $(VENV) outputs/*.nc outputs/*.h5 .pytest_cache
