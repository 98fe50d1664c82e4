# `make demo` and `make test` create .venv themselves and install what they need.
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
PKGS   := raltper_gym planners raltper_eval
export OMP_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: test demo lint install clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# the CPU build of torch first (a plain `torch` would pull a multi-GB CUDA build)
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[rl,highway,ray,video,zoo,dev,notebooks]"
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check $(PKGS) tests benchmarks
	$(VENV)/bin/ruff format --check $(PKGS) tests benchmarks
	$(VENV)/bin/mypy
	# the layers (raltper_eval -> planners -> raltper_gym), env independence, no import cycles
	$(VENV)/bin/lint-imports --no-cache

test: lint
	# one worker per core (pytest-xdist); derandomized property tests (tests/conftest.py);
	# pytest's exit 5 (no test ran) fails make
	$(PY) -m pytest -n auto --hypothesis-profile=ci

demo: $(STAMP)
	$(VENV)/bin/raltper demo

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
