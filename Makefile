# Bootstrap a local virtual environment and run the rig or its tests.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv suite test test-fast lint bench clean compiled

$(STAMP): pyproject.toml
	@echo "make: creating $(VENV) and installing the project with its dependencies (SUMO, CasADi, Zenoh, ...: a few minutes on a fresh machine)"
	@$(PY) -m venv $(VENV)
	@$(BIN)/pip install --quiet --upgrade pip
	@$(BIN)/pip install --quiet --progress-bar off -e '.[test]'
	@touch $(STAMP)
	@echo "make: $(VENV) ready"

venv: $(STAMP)

# Every run starts five Python processes; with PYTHONDONTWRITEBYTECODE set (as on some CI
# machines) each would compile the project's modules again, and the warner's first run after
# a change would compile its numba kernels inside a lockstep grant. The compiled J2735 codec
# (rlrws.j2735.fast) is generated and built in place; without a C compiler it says so and the
# codec runs on asn1tools. All three are incremental.
compiled: $(STAMP)
	@$(BIN)/python -m rlrws.j2735.fast.build
	@$(BIN)/python -m compileall -q rlrws hil rsu_sim obu_sim
	@echo "make: compiling the warner's numba kernels into their cache (seconds, once)"
	@$(BIN)/python -m rlrws.app.warmup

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
