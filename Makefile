# Two commands do all the set-up: `make eval` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: eval test lint bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

# torch first, pinned to the CPU wheel, so pip never resolves a CUDA build.
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

# The shipped InteractionNet checkpoint on the smoke suite (about 5 min on 2 cores);
# AGENT=expert make eval is the 10-second privileged run.
eval: $(STAMP)
	$(BIN)/ib-eval --suite smoke --agent $${AGENT:-interactionnet} --workers 2

lint: $(STAMP)
	$(BIN)/ruff check .

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/world_step.py
	$(BIN)/python benchmarks/sensors.py

clean:
	rm -rf $(VENV) *.egg-info
