# Two commands do all set-up on a fresh machine: `make demo` and `make test`.
# Each creates .venv when it is missing and installs what it needs.

PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint typecheck unit bench clean venv speech viewer-deps

venv: $(STAMP)

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (Python ≥ 3.11)"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# espeak-ng speaks the overview and the failure messages offline. Installed where root and
# apt allow; elsewhere the demo shows the sentences as text and says so once.
speech:
	@command -v espeak-ng >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	  { apt-get install -y -qq espeak-ng >/dev/null 2>&1 || \
	    { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq espeak-ng >/dev/null 2>&1; }; }; } || \
	  echo "espeak-ng not installed (no root or no apt): speech falls back to text"

# Debian's chromium: the viewer test screenshots the meshcat scene with it, headless.
viewer-deps:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	  { apt-get install -y -qq chromium >/dev/null 2>&1 || \
	    { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq chromium >/dev/null 2>&1; }; }; } || \
	  echo "chromium not installed (no root or no apt): the viewer test will fail"

demo: $(STAMP) speech
	$(BIN)/seatcane demo

lint: $(STAMP)
	$(BIN)/ruff check .

typecheck: $(STAMP)
	$(BIN)/mypy

# One pytest-xdist worker per logical CPU (psutil may count a 2-vCPU VM as one physical
# core, which "auto" would take); a module's tests stay on one worker (its fixtures are
# built once). PYTEST_WORKERS=0 runs them in this process.
PYTEST_WORKERS ?= logical

unit: $(STAMP)
	$(BIN)/pytest -q -n $(PYTEST_WORKERS) --dist loadscope

test: lint typecheck unit

bench: $(STAMP)
	$(BIN)/python experiments/bench/bench_render.py

clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .ruff_cache
