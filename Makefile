# Two commands on a fresh machine: `make demo` and `make test`. Each creates .venv if missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
CONSTRAINTS := .ci/constraints.txt

.PHONY: demo test lint bench clean

$(VENV)/.stamp-base: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -c $(CONSTRAINTS) -e .
	touch $@

$(VENV)/.stamp-test: pyproject.toml $(CONSTRAINTS) $(VENV)/.stamp-base
	$(PIP) install -q -c $(CONSTRAINTS) -e '.[test]'
	touch $@

demo: $(VENV)/.stamp-base
	$(VENV)/bin/sh-opt demo

test: $(VENV)/.stamp-test
	$(PY) -m ruff check sh_opt tests benchmarks
	$(PY) -m pytest

bench: $(VENV)/.stamp-test
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
