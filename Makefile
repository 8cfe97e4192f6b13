# The two commands: `make demo` and `make test`. Both create what they need on a fresh machine
# (a virtual environment in .venv, the CPU build of torch, the package with its test extra) and reuse it after.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.learch-installed
TORCH_CPU ?= torch==2.13.0
TORCH_INDEX ?= https://download.pytorch.org/whl/cpu

.PHONY: install demo test lint bench clean

install: $(STAMP)

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

# Torch first, as the CPU build from TORCH_INDEX when none is present (a plain `torch` requirement from PyPI
# pulls the CUDA build and its nvidia-* packages, about 4 GB more); then the package, which compiles the C
# planner from source. These are the README's pip steps ("Without make"), with every extra.
$(STAMP): pyproject.toml setup.py learch_torch/planning/_core.c learch_torch/planning/_search_grid.h learch_torch/planning/_heap.h learch_torch/planning/_batch.h learch_torch/planning/_soft.c learch_torch/chomp/_clearance.c | $(PY)
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q $(TORCH_CPU) --index-url $(TORCH_INDEX) || $(PY) -m pip install -q $(TORCH_CPU) || $(PY) -m pip install -q torch
	$(PY) -m pip install -q -e ".[test,bench,pedestrian,ray,geo,osm]"
	$(PY) -m pip install -q --no-deps "jupedsim==1.4.2" || echo "note: jupedsim not installed; simulating new pedestrian tracks is skipped"
	touch $(STAMP)

demo: $(STAMP)
	$(PY) scripts/demo.py

test: $(STAMP)
	$(PY) -m ruff check learch_torch scripts tests
	$(PY) -m mypy
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -q -n 2 --dist loadgroup

lint: $(STAMP)
	$(PY) -m ruff check learch_torch scripts tests
	$(PY) -m ruff format --check learch_torch scripts tests

bench: $(STAMP)
	$(PY) scripts/bench_planner.py

clean:
	rm -rf $(VENV) build *.egg-info learch_torch/planning/*.so
