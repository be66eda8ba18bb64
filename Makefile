# Every target that runs code depends on `install`, which builds .venv/ once and
# re-runs only when pyproject.toml or setup.py change.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test demo example-own-camera bench bench-generalization bench-convergence bench-ablations clean

install: $(STAMP)

$(STAMP): pyproject.toml setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip setuptools wheel
	$(BIN)/python -m pip install -q -e '.[dev,pretrained,onnx,ray]'
	touch $(STAMP)

test: install
	$(BIN)/python -m pytest -q -p no:cacheprovider tests

demo: install
	$(BIN)/python -m sgv3d_cli.demo

example-own-camera: install  # examples/own_camera.md's commands on a tiny world (about a minute)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/cli/test_own_camera_example.py

bench: install
	$(BIN)/python bench/run_all.py

bench-generalization: install
	OMP_NUM_THREADS=1 $(BIN)/python bench/heterologous.py --records docs/results/heterologous_records

bench-convergence: install
	OMP_NUM_THREADS=1 $(BIN)/python bench/convergence.py

bench-ablations: install  # after bench-generalization: it reuses that run's models
	OMP_NUM_THREADS=1 $(BIN)/python bench/heterologous_ablations.py

clean:
	rm -rf $(VENV) build *.egg-info
