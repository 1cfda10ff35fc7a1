# Two targets a new user needs: `make demo` (the main job) and `make test`. Both create .venv on first use.
VENV ?= .venv
PY := $(VENV)/bin/python

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[test]"
	touch $@

.PHONY: demo test bench gpu-check
demo: $(VENV)/.installed
	$(VENV)/bin/etsim demo

test: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q

bench: $(VENV)/.installed
	$(PY) benchmarks/render.py
	$(PY) benchmarks/events.py
	$(PY) benchmarks/dataset.py
	$(PY) benchmarks/tracker.py
	$(PY) benchmarks/env.py --threads 2

# On a GPU machine (no network; .whl/ and .gl/ from benchmarks/gpu_wheels.sh carried): one JSON record.
gpu-check:
	bash benchmarks/gpu_check.sh
