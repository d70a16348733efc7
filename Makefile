# redelta: every target bootstraps what it needs (venv, pip, colcon build) and is idempotent.
SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c
PYTHON ?= python3
VENV := .venv
VENV_STAMP := $(VENV)/.requirements-installed
WS := ros2_ws
BUILD_STAMP := $(WS)/install/.redelta-built
WS_SOURCES := $(shell find $(WS)/src -type f -not -path '*/__pycache__/*' -not -name '*.pyc' 2>/dev/null)
OUTPUT ?= output
# Every shell that runs our code: the venv, then the colcon overlay.
ENV := source $(VENV)/bin/activate && source $(WS)/install/setup.bash &&
PYTEST_ARGS ?= --durations=15

.PHONY: setup test test-core test-node test-integration demo bench docs lint clean

setup: $(BUILD_STAMP)

$(VENV_STAMP): requirements.txt
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -r requirements.txt
	@# the message wheels' CMake exports name their build machine's include folders
	$(VENV)/bin/python scripts/relocate_ros_cmake.py $(VENV)
	@touch $@

$(BUILD_STAMP): $(VENV_STAMP) $(WS_SOURCES)
	@# ament_cmake packages (redelta_interfaces) find ament and the messages in the venv
	source $(VENV)/bin/activate && export AMENT_PREFIX_PATH="$$VIRTUAL_ENV" \
	  CMAKE_PREFIX_PATH="$$VIRTUAL_ENV" && cd $(WS) && \
	  colcon --log-base log build --base-paths src --event-handlers console_cohesion- summary- \
	  > /dev/null 2> build-stderr.log || { cat build-stderr.log; exit 1; }
	@rm -f $(WS)/build-stderr.log
	@# numba checks only the timestamp of a kernel's own file, not of the kernels it calls:
	@# a build starts its cache afresh
	@find $(WS)/install \( -name '*.nbi' -o -name '*.nbc' \) -delete
	$(ENV) python -m redelta_core.kernel_cache config/robots/4n-3.yaml
	$(ENV) python -c 'from redelta_nodes.rolling_window import warm_up; warm_up()'
	@# `redelta ...` on PATH once the venv is active (ros2 run redelta_studies redelta in full ROS).
	@ln -sf ../../$(WS)/install/redelta_studies/lib/redelta_studies/redelta $(VENV)/bin/redelta
	@touch $@

# make test: two workers (pytest-xdist), a module's tests on one of them (tests/conftest.py)
XDIST ?= -n 2 --dist loadgroup --no-loadscope-reorder
test: setup
	$(ENV) python -m pytest $(XDIST) tests $(WS)/src/*/test $(PYTEST_ARGS)

test-core: setup
	$(ENV) python -m pytest tests/core $(PYTEST_ARGS)

test-node: setup
	$(ENV) python -m pytest tests/node $(PYTEST_ARGS)

test-integration: setup
	$(ENV) python -m pytest tests/integration $(PYTEST_ARGS)

# Extra demo options: make demo DEMO_ARGS="--robot config/robots/4n-1.yaml --payload 0.5"
DEMO_ARGS ?=
demo: setup
	$(ENV) python -m redelta_bringup.demo --output $(OUTPUT)/demo $(DEMO_ARGS)

bench: setup
	$(ENV) python bench/run.py --output $(OUTPUT)/bench --doc docs/benchmarks.md

# Regenerate the parameter tables of docs/nodes.md from the nodes' specs
docs: setup
	$(ENV) python -m redelta_nodes.parameter_docs docs/nodes.md docs/bags.md

# flake8 everywhere; each package's pep257 and licence checks (redelta_lint, as its colcon
# test runs them); mypy on the public API (mypy.ini)
lint: setup
	$(VENV)/bin/flake8 --max-line-length 99 $(WS)/src tests bench examples scripts
	$(ENV) python -m redelta_lint $(WS)/src/redelta_*
	$(ENV) mypy -m redelta_core.model.robot -m redelta_core.distribution \
	  -m redelta_core.distribution.distributor -m redelta_core.capability \
	  -m redelta_bringup.commander

clean:
	rm -rf $(WS)/build $(WS)/install $(WS)/log
