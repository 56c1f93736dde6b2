# Bootstrap a local virtual environment and run the rig or its tests.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv suite test test-fast lint bench clean compiled

# The dependencies install without byte-compiling: most of the 2 GB they unpack is never
# imported, and compiling all of it is most of an install's time (80 s against 30 s on two
# cores). Python writes a module's bytecode the first time something imports it, and make's
# commands write it even where PYTHONDONTWRITEBYTECODE is set (as on some CI machines): else
# each of a run's five processes would compile its imports again at every start. uv (from the
# package registry, into the venv) installs them: it fetches and unpacks in parallel, 15 s
# against pip's 41 s on a fresh two-core machine; where uv cannot be had or fails, pip does it.
unexport PYTHONDONTWRITEBYTECODE

$(STAMP): pyproject.toml
	@echo "make: creating $(VENV) and installing the project with its dependencies (SUMO, CasADi, Zenoh, ...: a minute or two on a fresh machine)"
	@$(PY) -m venv $(VENV)
	@$(BIN)/pip install --quiet uv && $(BIN)/uv pip install --quiet --python $(BIN)/python -e '.[test]' \
	  || { echo "make: uv could not install the dependencies; installing with pip"; \
	       $(BIN)/pip install --quiet --upgrade pip \
	       && $(BIN)/pip install --quiet --no-compile --progress-bar off -e '.[test]'; }
	@touch $(STAMP)
	@echo "make: $(VENV) ready"

venv: $(STAMP)

# Every run starts five Python processes: the bytecode of what they import is written once
# here (tools/compile_imports.py). The compiled J2735 codec (rlrws.j2735.fast, generated) and
# the warner's kernels (rlrws/prediction/kernels.py) are built in place with the machine's C
# compiler, at once, one a core; without a compiler each says so and its Python runs instead
# (asn1tools, the kernels as Python). The imports are compiled once the modules are there. All
# three are incremental.
compiled: $(STAMP)
	@echo "make: building the J2735 codec and the warner's kernels (seconds, once)"
	@$(BIN)/python -m rlrws.j2735.fast.build & codec=$$!; \
	  $(BIN)/python -m rlrws.prediction.kernels_build; kernels=$$?; \
	  wait $$codec && exit $$kernels
	@$(BIN)/python tools/compile_imports.py

suite: compiled  ## the main job: the HIL suite on every built-in scenario
	$(BIN)/rlrws-hil suite --out out/suite

# The tests run on TEST_WORKERS pytest-xdist workers: the process tests mostly wait (on their
# processes' start, on a realtime run's clock, on a timeout), so more workers than cores pay;
# 4 on two cores was the fastest measured (docs/performance.md, "Tests"). loadgroup keeps the
# tests of a module-scoped fixture on one worker (tests/conftest.py); -n 0 runs them in one.
TEST_WORKERS ?= 4
PYTEST_PARALLEL = -n $(TEST_WORKERS) --dist loadgroup

test: compiled  ## unit, integration and HIL tests
	$(BIN)/ruff check .
	$(BIN)/pytest -q $(PYTEST_PARALLEL) --durations=20

test-fast: compiled  ## the tests that start no process: unit and in-process integration
	$(BIN)/ruff check .
	$(BIN)/pytest -q $(PYTEST_PARALLEL) -m "not hil and not processes"

bench: compiled
	$(BIN)/rlrws-hil bench --json out/bench.json

clean:
	rm -rf $(VENV) out
