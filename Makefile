# Fresh-machine entry points: each target creates .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install serve test bench clean

$(STAMP): pyproject.toml clients/pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# CPU torch from the local wheel first, so no CUDA build is pulled in.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[dev]' -e './clients[datasets]'
	touch $(STAMP)

install: $(STAMP)

serve: $(STAMP)
	$(BIN)/vaora serve

test: $(STAMP)
	$(BIN)/python -m pytest -q -m 'not slow'

bench: $(STAMP)
	$(BIN)/python benchmarks/speed_phyre.py
	$(BIN)/python benchmarks/fidelity_phyre.py

clean:
	rm -rf $(VENV)
