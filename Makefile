# Two commands on a fresh machine: `make demo` and `make test`. Each creates .venv if missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
CONSTRAINTS := .ci/constraints.txt

.PHONY: demo test lint bench clean serve

$(VENV)/.stamp-base: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -c $(CONSTRAINTS) -e .
	touch $@

$(VENV)/.stamp-test: pyproject.toml $(CONSTRAINTS) $(VENV)/.stamp-base
	$(PIP) install -q -c $(CONSTRAINTS) -e '.[test]'
	touch $@

$(VENV)/.stamp-service: pyproject.toml $(CONSTRAINTS) $(VENV)/.stamp-base
	$(PIP) install -q -c $(CONSTRAINTS) -e '.[service]'
	touch $@

# the hunt service with the paper's lab as a sample environment (sh_opt/service/README.md)
serve: $(VENV)/.stamp-service
	$(VENV)/bin/sh-opt serve --data hunt-data --sample-lab

demo: $(VENV)/.stamp-base
	$(VENV)/bin/sh-opt warm-up
	$(VENV)/bin/sh-opt demo

# The web pages' browser test (tests/service/test_browser.py) needs Debian's Chromium; install
# it once when it is missing (as root, as CI runs; otherwise say so: the test then skips outside
# CI and fails under CI).
CHROMIUM := /usr/bin/chromium
$(CHROMIUM):
	@if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium chromium-driver; \
	else echo "make: $(CHROMIUM) missing and not root: apt-get install chromium chromium-driver"; fi

test: $(VENV)/.stamp-test $(CHROMIUM)
	$(PY) -m ruff check sh_opt tests benchmarks
	$(PY) -m pytest

# the quick benchmarks; every other script and its command is in the README's Performance section
bench: $(VENV)/.stamp-test
	$(PY) benchmarks/bench_policies.py --runs 5
	$(PY) benchmarks/bench_formats.py --runs 5
	$(PY) benchmarks/bench_tsp.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
