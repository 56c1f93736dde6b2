# Bootstrap a local virtual environment and run the rig or its tests.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv suite test lint bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

suite: $(STAMP)  ## the main job: the HIL suite on every built-in scenario
	$(BIN)/rlrws-hil suite --out out/suite

test: $(STAMP)  ## unit, integration and HIL tests
	$(BIN)/ruff check .
	$(BIN)/pytest -q

bench: $(STAMP)
	$(BIN)/rlrws-hil bench --json out/bench.json

clean:
	rm -rf $(VENV) out
