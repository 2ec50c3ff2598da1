# Fresh-machine entry points: `make demo` (install + main job on a small default) and
# `make test` (install + the whole test suite, as CI runs it).
SHELL := /bin/bash
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# the newest versions pyproject.toml's ranges allow, apart from the lock (make test-latest)
LATEST ?= .venv-latest
# pytest-xdist processes for the suite, one per logical core: most tests are single-threaded
# Python (TEST_WORKERS=0: all in one process)
TEST_WORKERS ?= $(shell nproc 2>/dev/null || echo 2)

.PHONY: setup sysdeps browser demo test fuzz test-latest lock perf perf-smoke wheel-check docs clean

# open3d needs the system library libusb-1.0 to import: install it where it is missing.
sysdeps:
	@if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing libusb-1.0-0 (needed by open3d)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null; \
	  else \
	    echo "open3d needs libusb-1.0: install it (Debian/Ubuntu: sudo apt-get install libusb-1.0-0)"; exit 1; \
	  fi; \
	fi

$(VENV)/.installed: pyproject.toml constraints.txt
	@$(MAKE) --no-print-directory sysdeps
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -c constraints.txt -e '.[all,test]'
	@touch $@

setup: $(VENV)/.installed

demo: setup
	$(BIN)/houses3k generate --out out/houses3k --batches 6 --sets A-B --houses 40-44
	$(BIN)/houses3k show BAT6_SETA_HOUSE44 --out out/BAT6_SETA_HOUSE44.png

# the leaderboard page's test runs it in headless Chromium: install Debian's where missing (as root)
browser:
	@if ! command -v chromium >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing chromium (for the leaderboard page test)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else \
	    echo "no chromium: the leaderboard page test will be skipped (install Debian's chromium to run it)"; \
	  fi; \
	fi

test: setup browser
	$(BIN)/ruff check .
	@$(MAKE) --no-print-directory perf-smoke
	@$(MAKE) --no-print-directory wheel-check
	@$(MAKE) --no-print-directory docs
	$(BIN)/python -m pytest -q -ra -n $(TEST_WORKERS)

# Longer than CI: the service fuzzed against its schema with many more examples an operation, and
# the property tests (tests/*/test_*_properties.py) at the hypothesis profile "fuzz", fresh randomness
FUZZ_EXAMPLES ?= 400
fuzz: setup
	FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) HYPOTHESIS_PROFILE=fuzz $(BIN)/python -m pytest -q -ra -n $(TEST_WORKERS) \
	  tests/benchmark/test_api_contract.py tests/houses3k/test_house_properties.py tests/scanrl/test_config_properties.py

# The documentation site (docs/, mkdocs.yml) into site/; a broken link or reference fails it.
docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

# The wheel and sdist, installed from the lock in fresh venvs and used from outside the checkout
# (.ci/wheel-check says what it checks).
wheel-check: setup
	PY=$(PY) bash .ci/wheel-check

# The suite against the newest releases the ranges allow, in a venv of its own, to see a break
# coming before it reaches a fresh install; CI keeps the lock. torch stays at the CPU wheel on
# disk (any other version is a multi-GB CUDA download). The versions it ran are in $(LATEST)/versions.txt.
test-latest: sysdeps browser
	rm -rf $(LATEST)
	$(PY) -m venv $(LATEST)
	$(LATEST)/bin/pip install -q --upgrade pip
	$(LATEST)/bin/pip install -q --upgrade --upgrade-strategy eager 'torch==2.13.0' -e '.[all,test]'
	$(LATEST)/bin/pip freeze --exclude-editable | sed 's/+cpu$$//' > $(LATEST)/versions.txt
	@echo "versions that differ from the lock (< lock, > latest):"; \
	  diff <(grep -v '^#' constraints.txt | sort -f) <(sort -f $(LATEST)/versions.txt) | grep '^[<>]' || echo "  none"
	$(LATEST)/bin/ruff check .
	$(LATEST)/bin/python -m pytest -q -ra -n $(TEST_WORKERS)

# After a green test-latest: take its versions as the new lock (the header is kept). Then
# regenerate the dataset and update houses3k/release.py: a test holds the two together.
lock:
	@test -f $(LATEST)/versions.txt || { echo "run make test-latest first"; exit 1; }
	{ grep '^#' constraints.txt; cat $(LATEST)/versions.txt; } > constraints.txt.new && mv constraints.txt.new constraints.txt

perf: setup
	$(BIN)/pip install -q -c constraints.txt -e '.[perf]'
	$(BIN)/python perf/generate.py
	$(BIN)/python perf/texel_density.py
	$(BIN)/python perf/render.py
	$(BIN)/python perf/env_step.py
	$(BIN)/python perf/step_costs.py
	$(BIN)/python perf/sensors.py
	$(BIN)/python perf/ray_collection.py
	$(BIN)/python perf/reset.py
	$(BIN)/python perf/csg_bodies.py
	$(BIN)/python perf/agents.py
	$(BIN)/python perf/executor.py
	$(BIN)/python perf/leaderboard_service.py
	$(BIN)/python perf/leaderboard_load.py
	$(BIN)/python perf/plan.py
	$(BIN)/python perf/qc.py
	$(BIN)/python perf/cli_help.py

# Every perf/ script on its smallest input, so a script that no longer runs is seen in CI; the
# figures are printed, not asserted (on a shared CI machine they say little). `make perf` runs
# them at their real sizes.
perf-smoke: setup
	$(BIN)/pip install -q -c constraints.txt -e '.[perf]'
	$(BIN)/python perf/generate.py --batches 1 --houses 1
	$(BIN)/python perf/texel_density.py --densities 25,50 --batches 1 --houses 1
	$(BIN)/python perf/render.py
	$(BIN)/python perf/env_step.py --steps 20 --envs 2 --ref-steps 2
	$(BIN)/python perf/step_costs.py --steps 20 --envs 2
	$(BIN)/python perf/sensors.py --steps 10 --rounds 1
	$(BIN)/python perf/ray_collection.py --envs 2 --steps 10 --actors 1,2
	$(BIN)/python perf/reset.py --houses BAT1_SETA_HOUSE1
	$(BIN)/python perf/csg_bodies.py --batches 1 --houses 1-2 --workers 1
	$(BIN)/python perf/agents.py --steps 2 --train-steps 64 --houses 2
	$(BIN)/python perf/executor.py --batches 1 --sets A --houses 1-2 --workers 2
	$(BIN)/python perf/leaderboard_service.py --submissions 2 --max-houses 1
	$(BIN)/python perf/leaderboard_load.py --clients 4 --seconds 4 --board 1
	$(BIN)/python perf/plan.py --max-views 5
	$(BIN)/python perf/ceiling.py --houses BAT10_SETA_HOUSE12
	$(BIN)/python perf/qc.py --houses BAT1_SETA_HOUSE11 --azimuths 6
	$(BIN)/python perf/cli_help.py --repeat 1
	@echo "perf-smoke: every perf/ script ran"

clean:
	rm -rf out .pytest_cache site $(LATEST)
