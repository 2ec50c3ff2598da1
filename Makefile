# Fresh-machine entry points: `make demo` (install + main job on a small default) and
# `make test` (install + the whole test suite, as CI runs it).
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: setup browser demo test perf clean

# open3d needs the system library libusb-1.0 to import: install it where it is missing.
$(VENV)/.installed: pyproject.toml constraints.txt
	@if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing libusb-1.0-0 (needed by open3d)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null; \
	  else \
	    echo "open3d needs libusb-1.0: install it (Debian/Ubuntu: sudo apt-get install libusb-1.0-0)"; exit 1; \
	  fi; \
	fi
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -c constraints.txt -e '.[test]'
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
	$(BIN)/python -m pytest -q -ra

perf: setup
	$(BIN)/pip install -q -c constraints.txt -e '.[perf]'
	$(BIN)/python perf/generate.py
	$(BIN)/python perf/render.py
	$(BIN)/python perf/env_step.py
	$(BIN)/python perf/agents.py
	$(BIN)/python perf/executor.py

clean:
	rm -rf out .pytest_cache
