# Two jobs on a fresh machine:  `make demo` (install + run the expert demo)  and  `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
# CPU wheel of torch, installed before the project so the `rl` extra does not pull a CUDA build.
TORCH ?= torch==2.13.0

.PHONY: demo test install install-dev lint bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

install: $(PY)
	$(PY) -m pip install --quiet -e .

install-dev: $(PY)
	$(PY) -m pip install --quiet $(TORCH)
	$(PY) -m pip install --quiet -e '.[all]'

demo: install
	$(VENV)/bin/bjadwa demo

lint: install-dev
	$(PY) -m ruff check .

test: install-dev
	$(PY) -m ruff check .
	SDL_VIDEODRIVER=dummy MPLBACKEND=Agg BJADWA_QUICK=1 $(PY) -m pytest -n 2 --nbmake tests notebooks

bench: install-dev
	$(PY) benchmarks/planning.py
	$(PY) benchmarks/env_throughput.py

clean:
	rm -rf $(VENV) build *.egg-info
