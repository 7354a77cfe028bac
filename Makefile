# Two commands set up a fresh machine completely (README.md):
#   make run    the main job: a scenario run that records a bag and prints a summary
#   make test   static checks + the whole test suite
# For development: make test-fast (the static checks and the cores' tests, no DDS: under 2 minutes).
# make picture redraws the README's picture (docs/fig6_9_active_passive.png).
# Both first run tools/bootstrap.sh, which is idempotent and skips what is current.

VENV := .venv
PY := $(VENV)/bin/python
SCENARIO ?= fig6_9_active_passive
RUN_ARGS ?= --single-process
PYTEST_ARGS ?=
# pytest-xdist workers for the suite (each its own ROS domain, tests/conftest.py); 1 runs it in this process
PYTEST_WORKERS ?= 3
XDIST = $(if $(filter 1,$(PYTEST_WORKERS)),-p no:xdist,-n $(PYTEST_WORKERS) --dist loadscope)
# one BLAS thread per process: the suite's processes already fill both cores, and OpenBLAS's spinning
# threads in each of them made the linear-algebra tests several times slower
BLAS1 = OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

.PHONY: setup test test-fast lint mypy check pytest pytest-parallel pytest-serial run picture lock clean distclean

setup:
	@bash tools/bootstrap.sh

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

mypy: setup
	$(VENV)/bin/mypy

check: lint mypy

# the suite on the workers, then alone the tests that load the CPU on purpose or run on the wall clock
# (marker serial); exit 5 (nothing selected, e.g. PYTEST_ARGS=-k that picks none in a phase) counts as passed
pytest-parallel: setup
	$(BLAS1) $(PY) -m pytest $(XDIST) -m "not serial" $(PYTEST_ARGS) || [ $$? -eq 5 ]

pytest-serial: setup
	$(BLAS1) $(PY) -m pytest -p no:xdist -m serial $(PYTEST_ARGS) || [ $$? -eq 5 ]

pytest: pytest-parallel
	@$(MAKE) --no-print-directory pytest-serial

# mypy (one core's half minute) beside the parallel phase, the serial phase on a quiet machine after both
test: lint
	@$(MAKE) --no-print-directory -j2 mypy pytest-parallel
	@$(MAKE) --no-print-directory pytest-serial

test-fast: check
	$(BLAS1) $(PY) -m pytest $(XDIST) -m "not ros and not slow" $(PYTEST_ARGS)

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
