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

.PHONY: setup test demo docs-pictures bench lint format clean distclean bags shipped-checkpoint score real-transfer-checkpoint

setup: $(STAMP)

$(STAMP): requirements/base.txt requirements/constraints.txt requirements/nodeps.txt setup.py msg_defs/CMakeLists.txt $(wildcard msg_defs/msg/*.msg msg_defs/srv/*.srv) scripts/setup_venv.sh
	PYTHON=$(PYTHON) bash scripts/setup_venv.sh
	touch $(STAMP)

test: setup
	$(VPY) -m pytest -q

# The overlay and logs go to out/ (ignored by git): a demo run leaves the checkout clean.
demo: setup
	$(VPY) -m geolang_core.cli demo

# Refresh the README's demo picture (docs/demo_overlay.png) from a passing demo run.
docs-pictures: setup
	$(VPY) -m geolang_core.cli demo --docs-overlay docs/demo_overlay.png

bench: setup
	$(VPY) -m geolang_core.cli bench all

# Rebuild the bundled CI/demo bags (deterministic: byte-identical output for the same seed).
bags: setup
	$(VPY) -m geolang_ros.demo.make_bags --out bags/ --seed 7

# Reproduce the shipped checkpoint from scratch (about 2 h on a 2-core CPU: 12-17 min data with physics
# labels, 100 min training; the steps that fit depend on the CPU: native bf16 about 1.7x fp32).
shipped-checkpoint: setup
	$(VPY) -m geolang_core.cli synth --out data/synth_train2k --scenes 2000 --seed 1000 --workers 2
	$(VPY) -m geolang_core.cli train --config configs/train/tiny_semantic_aux.yaml --data data/synth_train2k \
	    --out runs/semantic-aux --threads 2 --workers 0
	cp runs/semantic-aux/best_iou.safetensors geolang_core/checkpoints/geolang-tiny-synth.safetensors
	cp runs/semantic-aux/best_iou.json geolang_core/checkpoints/geolang-tiny-synth.json

# Train a checkpoint for real RealSense frames (configs/train/real_transfer.yaml) in at most
# REAL_TRANSFER_MINUTES, data included: the training budget is the recipe's, shortened by however much
# the data took beyond its share. Writes runs/real-transfer/ only; shipping it is the recipe's cp step.
REAL_TRANSFER_DATA := data/synth_real2k
REAL_TRANSFER_MINUTES := 150
# Extra geolang train arguments, for a smoke run of this target on a small set, e.g.
# make real-transfer-checkpoint REAL_TRANSFER_DATA=/tmp/real8 REAL_TRANSFER_ARGS='--steps 2 --out /tmp/rt'
REAL_TRANSFER_ARGS ?=
real-transfer-checkpoint: setup
	@start=$$(date +%s); \
	if [ ! -f $(REAL_TRANSFER_DATA)/OCID_sub_class_dict.py ]; then \
	  $(VPY) -m geolang_core.cli synth --out $(REAL_TRANSFER_DATA) --scenes 2000 --seed 1000 --look realistic \
	    --grasp-labels physics --workers 2 --overwrite || exit 1; \
	fi; \
	budget=$$($(VPY) -m geolang_core.train.budget configs/train/real_transfer.yaml $(REAL_TRANSFER_MINUTES) $$start) \
	  || exit 1; \
	echo "real-transfer-checkpoint: training budget $$budget min"; \
	$(VPY) -m geolang_core.cli train --config configs/train/real_transfer.yaml --data $(REAL_TRANSFER_DATA) \
	    --out runs/real-transfer --threads 2 --workers 0 --time-budget $$budget $(REAL_TRANSFER_ARGS)

# Score a checkpoint once on fresh seeds, every figure we report (geolang score; about 40 min on a
# 2-core CPU with five simtrial seeds): make score SEED=S SIM_SEEDS="A B C D E" [CHECKPOINT=...]
# SEED and SIM_SEEDS must never have been used for a choice (docs/experiments.md lists the used ones).
CHECKPOINT ?= geolang_core/checkpoints/geolang-tiny-synth.safetensors
SIM_SEEDS ?=
REAL_BOXES := ../shared/fixtures/real_rgbd
score: setup
	@if [ -z "$(SEED)" ]; then echo 'make score: give SEED=<a fresh seed> (and SIM_SEEDS="...")' >&2; exit 2; fi
	$(VPY) -m geolang_core.cli score --checkpoint $(CHECKPOINT) --seed $(SEED) --sim-seeds $(SIM_SEEDS) \
	    $(if $(wildcard $(REAL_BOXES)/queries.json),--real $(REAL_BOXES))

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
