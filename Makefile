# helix: the two commands are `make demo` (the main job) and `make test` (the test suite).
# Each sets up what it needs on first use (venv, CMake path fix, colcon build) and skips what
# is already done. PYTHON picks the interpreter for the venv (3.10-3.13).

PYTHON ?= python3
ROUTE := $(if $(filter jazzy,$(ROS_DISTRO)),native,pypi)
VENV_STAMP := .venv/.helix-installed-$(ROUTE)
BUILD_STAMP := ros2_ws/install/.helix-built
PACKAGE_SOURCES := $(shell find helix_* -type f \
	! -path '*/__pycache__/*' ! -name '*.pyc' 2>/dev/null)
REQUIREMENTS := $(if $(filter native,$(ROUTE)),requirements/python-native.txt requirements/rerun-native.txt,\
	requirements/ros-jazzy-pypi.txt requirements/python.txt requirements/constraints.txt)

.PHONY: setup demo test lint clean

setup: $(BUILD_STAMP)

$(VENV_STAMP): $(REQUIREMENTS) tools/setup_venv.sh tools/fix_wheel_cmake_paths.py tools/check_platform.sh
	@tools/setup_venv.sh $(PYTHON) $(ROUTE)

$(BUILD_STAMP): $(VENV_STAMP) $(PACKAGE_SOURCES) tools/build_workspace.sh
	@tools/build_workspace.sh

# The main job: the paper's Fig. 6 mission through the whole node graph (DEMO_ARGS: options).
# It is helix_bringup's installed `main_job` entry point (bin/main_job links to `helix`).
demo: setup
	@tools/in_env.sh main_job $(DEMO_ARGS)

# The whole test suite (PYTEST_ARGS: extra pytest options, e.g. PYTEST_ARGS="-k fuzzy").
test: setup
	@HELIX_REQUIRE_ROS=1 tools/in_env.sh python -m pytest $(PYTEST_ARGS)

# Lint, format check and types (configured in pyproject.toml); zero findings, run by CI.
lint: $(VENV_STAMP)
	@tools/in_env.sh sh -c 'ruff check . && ruff format --check . && mypy'

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
