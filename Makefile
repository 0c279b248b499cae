# halfcar-sym: set-up, generation, tests, benchmarks.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
BENCH_STAMP := $(VENV)/.bench-installed

.PHONY: install generate test test-all bench lint demo clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

generate: install
	$(PY) -m halfcar_sym.codegen generated

test: install
	$(PY) -m pytest -q -n 2 --dist loadfile -m "not slow"

# the slow tests include comparisons with the peers the benchmarks install (qpmr, tdcpy)
test-all: $(BENCH_STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile

$(BENCH_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install --quiet -e '.[bench]'
	touch $(BENCH_STAMP)

bench: $(BENCH_STAMP)
	$(PY) -m bench

lint: install
	$(PY) -m ruff check .

demo: install
	$(VENV)/bin/halfcar reproduce --out report

# numba checks a cached kernel against its own file only: after editing a module that
# other cached kernels call, drop the caches so nothing stale is loaded.
clean:
	rm -rf build dist *.egg-info .pytest_cache .ruff_cache
	find . -path ./$(VENV) -prune -o \( -name '*.nbi' -o -name '*.nbc' \) -print -exec rm -f {} +
