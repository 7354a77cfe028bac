# Two commands set up a fresh machine completely (README.md):
#   make run    the main job: a scenario run that records a bag and prints a summary
#   make test   static checks + the whole test suite
# For development: make test-fast (the static checks and the cores' tests, no DDS: under 2 minutes).
# Both first run tools/bootstrap.sh, which is idempotent and skips what is current.

VENV := .venv
PY := $(VENV)/bin/python
SCENARIO ?= fig6_9_active_passive
RUN_ARGS ?= --single-process
PYTEST_ARGS ?=

.PHONY: setup test test-fast check pytest run picture lock clean distclean

setup:
	@bash tools/bootstrap.sh

check: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

pytest: setup
	$(PY) -m pytest $(PYTEST_ARGS)

test: check pytest

test-fast: check
	$(PY) -m pytest -m "not ros and not slow" $(PYTEST_ARGS)

run: setup
	$(VENV)/bin/traction run $(SCENARIO) $(RUN_ARGS)

picture: setup
	bash tools/make_picture.sh docs

lock: setup
	$(PY) tools/lock.py

clean:
	rm -rf build .pytest_cache .mypy_cache .ruff_cache

distclean: clean
	rm -rf $(VENV)
