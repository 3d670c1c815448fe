# Two commands do all the set-up: `make reproduce` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: reproduce test test-fast lint wheel-check bench lab install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test,bench,peers,dense,robots,controller,pareto,sim,ros]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (alcpso)" >/dev/null
	touch $(STAMP)

install: $(STAMP)

reproduce: $(STAMP)
	$(BIN)/alcpso reproduce --out reports

# Tests run on every core, up to four (pytest-xdist); a file stays on one worker (tests/conftest.py).
PARALLEL := -n auto --maxprocesses=4 --dist loadgroup

# Everything, as CI runs it: the linter, then every test (notebooks included).
test: lint
	$(BIN)/python -m pytest $(PARALLEL)

# The edit-test loop: every test but the ones marked slow (notebooks, clusters, subprocess-heavy runs).
test-fast: lint
	$(BIN)/python -m pytest $(PARALLEL) -m "not slow"

lint: $(STAMP)
	$(BIN)/ruff check .

# The package as a user gets it from `pip install`: a wheel in a fresh virtualenv, run from a folder
# outside the checkout, so that only what the wheel ships (notebooks, data, environment) is there.
wheel-check: $(STAMP)
	rm -rf build/wheel-check
	$(BIN)/python -m pip wheel --quiet --no-deps --wheel-dir build/wheel-check/dist .
	$(PYTHON) -m venv build/wheel-check/venv
	build/wheel-check/venv/bin/python -m pip install --quiet build/wheel-check/dist/alcpso-*.whl
	cd "$$(mktemp -d)" && $(CURDIR)/build/wheel-check/venv/bin/python -c \
	    "import alcpso, sys; assert 'site-packages' in alcpso.__file__, alcpso.__file__; print('alcpso from', alcpso.__file__)" && \
	  $(CURDIR)/build/wheel-check/venv/bin/alcpso evaluate --h 7.5,7.5,7.5,7.5,7.5,7.5,7.5,7.5 && \
	  $(CURDIR)/build/wheel-check/venv/bin/alcpso reproduce --out wheel-reports --only 02 --budget quick && \
	  test -s wheel-reports/figures/fig2.png && test -s wheel-reports/notebooks/02_initial_trajectory.html

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py --out reports/benchmarks.md

lab: $(STAMP)
	$(BIN)/jupyter lab notebooks/

clean:
	rm -rf $(VENV) build *.egg-info
