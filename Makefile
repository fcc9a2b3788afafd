# The two commands a newcomer needs: `make demo` and `make test`.
# Both create .venv on first use (CPU PyTorch 2.13.0 only, never a CUDA build).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint bench clean

# The exact CPU build of torch first (it lies on this machine's disk); the package itself
# states a compatible range, which the installed wheel then satisfies. The editable install
# puts the checkout's root on sys.path (compat mode), so `import baroinv` finds this package
# even from a script beside a clone folder named baroinv (a namespace package otherwise).
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check 'torch==2.13.0'
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev,cluster,readers]' \
		--config-settings editable_mode=compat
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m baroinv.demo

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m pytest -q -n 2 --dist loadfile

# Runs the benchmark scripts (about 40 min on 2 cores) and writes docs/benchmarks.md.
bench: $(STAMP)
	$(PY) -m baroinv.comparisons.bench.report --out docs/benchmarks.md

clean:
	rm -rf $(VENV) demo-output .pytest_cache
