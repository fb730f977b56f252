# GeoLanG-ROS. `make setup` builds .venv; `make test` runs the suite; `make demo` the main job.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.geolang-setup-stamp
MSG_BUILD := build/geolang_msgs
# Loopback-only ROS for everything started from here (tests, demo, benchmarks).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/config/fastdds.xml
export PYTHONUNBUFFERED := 1

.PHONY: setup test demo bench lint format clean distclean

setup: $(STAMP)

$(STAMP): requirements/base.txt requirements/constraints.txt requirements/nodeps.txt setup.py msg_defs/CMakeLists.txt $(wildcard msg_defs/msg/*.msg msg_defs/srv/*.srv) scripts/setup_venv.sh
	PYTHON=$(PYTHON) bash scripts/setup_venv.sh
	touch $(STAMP)

test: setup
	$(VPY) -m pytest -q

demo: setup
	$(VPY) -m geolang_core.cli demo

bench: setup
	$(VPY) -m geolang_core.cli bench all

lint: setup
	$(VENV)/bin/ruff check geolang_core geolang_ros tests launch
	$(VENV)/bin/ruff format --check geolang_core geolang_ros tests launch

format: setup
	$(VENV)/bin/ruff format geolang_core geolang_ros tests launch
	$(VENV)/bin/ruff check --fix geolang_core geolang_ros tests launch

clean:
	rm -rf build *.egg-info .pytest_cache

distclean: clean
	rm -rf $(VENV)
