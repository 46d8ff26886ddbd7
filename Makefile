# Entry points for a fresh machine: `make demo` (main job on the default data), `make test`
# (everything), `make test-fast` (without the slow end-to-end tests) and `make lab`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install demo test test-fast lab bench clean

$(STAMP): pyproject.toml requirements/constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# torch first and pinned, so that no resolver step can pull a CUDA build
	$(BIN)/pip install -q torch==2.13.0 -c requirements/constraints.txt
	$(BIN)/pip install -q -e ".[dev,lab,deploy]" -c requirements/constraints.txt
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/gava-lab demo

# one test process per core (pytest-xdist -n auto), each at one thread; tests marked with one
# xdist_group share a worker, and so the module fixture they share is built once
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadgroup

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" -n auto --dist loadgroup

# The notebooks are jupytext py:percent files, not paired with .ipynb: jupytext's contents
# manager (a server extension of the lab extra) opens each .py as a notebook, listed once; the
# settings override makes a double click open it as a notebook.
LAB_SETTINGS := $(VENV)/share/jupyter/lab/settings/overrides.json
lab: $(STAMP)
	mkdir -p $(dir $(LAB_SETTINGS))
	cp notebooks/.jupyterlab-overrides.json $(LAB_SETTINGS)
	$(BIN)/jupyter lab --notebook-dir=notebooks $(if $(filter 0,$(shell id -u)),--allow-root,)

bench: $(STAMP)
	$(BIN)/python benchmarks/simulate_default.py
	$(BIN)/python benchmarks/preprocess_throughput.py
	$(BIN)/python benchmarks/loader_throughput.py --detection-area cslstm
	$(BIN)/python benchmarks/loader_throughput.py --detection-area wide
	$(BIN)/python benchmarks/highd_throughput.py
	$(BIN)/python benchmarks/model_speed.py --detection-area cslstm --threads 1
	$(BIN)/python benchmarks/model_speed.py --detection-area wide --threads 1
	$(BIN)/python benchmarks/train_loop_speed.py --threads 1

clean:
	rm -rf $(VENV)
