# dobhsmic: the two commands of the README.
#   make run    set everything up (first time only) and run the main job
#   make test   set up if needed and run the whole test suite (lint and mypy included)
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= results/exp3_-40N
GAIN_SET ?= sim_tuned
CALIBRATE ?= true
COMPOSED ?= false
BENCH_ARGS ?=

.PHONY: setup run test test-fast bench report description clean

setup:
	@./scripts/setup.sh

run: setup
	@$(BIN)/dobhsmic experiment config/scenarios/exp3.yaml --set controller.desired_force_n=-40 \
		--set controller.gain_set=$(GAIN_SET) --set observer.free_space_calibration=$(CALIBRATE) \
		--ros $(if $(filter true,$(COMPOSED)),--composed) --out $(OUT)

# Two phases, one command: the pure-CPU modules on two workers, then the tests marked serial
# (ROS, real-time, wall-clock, DDS; test/conftest.py decides) alone, so timing stays quiet.
test: setup
	@$(BIN)/python -m pytest -q -n 2 --dist loadfile -m 'not serial' && \
		$(BIN)/python -m pytest -q -m serial

test-fast: setup
	@$(BIN)/python -m pytest -q -m 'not ros and not slow'

bench: setup
	@$(BIN)/python -m benchmarks $(BENCH_ARGS)

report: setup
	@$(BIN)/dobhsmic report

description: setup
	@$(BIN)/python -m dobhsmic.core.description

clean:
	rm -rf build install log results .pytest_cache .mypy_cache .ruff_cache
