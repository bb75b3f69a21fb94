# levyglass: `make run` and `make test` each set up .venv when it is missing.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
SCALE  ?= quick
OUT    ?= results/$(SCALE)

.PHONY: run test test-slow bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	$(PY) -m levyglass._warmup
	touch $@

run: $(VENV)/.installed
	$(VENV)/bin/levyglass reproduce --scale $(SCALE) --out $(OUT)

test: $(VENV)/.installed
	$(PY) -m pytest -q

test-slow: $(VENV)/.installed
	$(PY) -m pytest -q -m slow

# the speed figures of BENCHMARKS.md (about 10 minutes on 2 quiet cores)
bench: $(VENV)/.installed
	$(PY) bench/bench_pack.py target --repeat 3
	$(PY) bench/bench_transport.py --r-max 50 --rays 1e5 --workers 1 2 --repeat 5
	$(PY) bench/bench_sweep.py --repeat 3

clean:
	rm -rf $(VENV) results .pytest_cache
