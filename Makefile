# JumpER: the two commands a newcomer needs are `make demo` and `make test`. Both set everything up first
# (scripts/bootstrap.sh: idempotent, seconds when nothing changed).
SHELL := /bin/bash
.DEFAULT_GOAL := help

# Extra pytest arguments, e.g. make test PYTEST_ARGS='-k roundtrip -x'
PYTEST_ARGS ?=
# Benchmarks to run (default: every bench/*.py), e.g. make bench BENCH=bench/bench_heightmap.py
BENCH ?=

.PHONY: help bootstrap test demo bench

help:
	@echo "make demo       set up, then run the closed-loop demo (sim + controller)"
	@echo "make test       set up, then run the whole test suite (tests/)"
	@echo "make bootstrap  set up only: .venv, pinned packages, ROS fixes, colcon build of ros2_ws"
	@echo "make bench      set up, then run every benchmark in bench/ (BENCH=bench/x.py for one)"

bootstrap:
	@scripts/bootstrap.sh

test: bootstrap
	@scripts/run_tests.sh $(PYTEST_ARGS)

# The closed loop: sim_node + controller + recorder as separate processes. Options: make demo DEMO_ARGS="--help"
DEMO_ARGS ?=
demo: bootstrap
	@scripts/with_ros.sh python scripts/demo.py $(DEMO_ARGS)

bench: bootstrap
	@scripts/run_bench.sh $(BENCH)
