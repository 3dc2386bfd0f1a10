# One-command setup, build and test for a fresh Debian machine (run as root).
#   make experiments   set up what is missing, build, run the paper's experiments
#   make test          set up what is missing, run every Rust and Python test
# Every target is idempotent: stamps under build/ make a second run fast.

SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
BUILD := build
# libegl1 libegl-mesa0 libgl1-mesa-dri: offscreen (EGL, software) rendering of the run videos;
# chromium: the report page's headless-browser test; nftables: the random-loss tests.
DEB_PACKAGES := liblcm-dev liblcm-bin libmujoco-dev pkg-config iproute2 valgrind util-linux \
  libegl1 libegl-mesa0 libgl1-mesa-dri chromium nftables
LCM_FILES := $(wildcard lcm_types/lcm/*.lcm)
LCM_PYTHON := $(BUILD)/lcm_python
CARGO_FLAGS := --release --locked

.PHONY: all setup multicast deps venv orchestration-package lcm-python build fmu lint test test-python experiments sweep capability test-importer test-fmu-experiment1 bench fuzz soak clean

all: build

setup: deps venv orchestration-package lcm-python multicast

# udpm with ttl=0 needs a route for the LCM multicast group; added on lo only when none exists.
multicast:
	@bash lcm_types/transport/setup-loopback-multicast.sh

# Debian packages: installed only when one is missing.
deps: $(BUILD)/.deps-stamp
$(BUILD)/.deps-stamp: Makefile
	@mkdir -p $(BUILD)
	@missing=$$(for p in $(DEB_PACKAGES); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q '^install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages: $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	fi
	@touch $@

# Project-local Python environment from the one pinned requirements file.
venv: $(VENV)/.requirements-stamp
$(VENV)/.requirements-stamp: requirements.txt
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.txt
	@touch $@

# The orchestration package installed (not editable) into the venv, as a cluster worker installs it;
# reinstalled when its code changes. The client still runs the checkout (PYTHONPATH=$(CURDIR)).
ORCH_SOURCES := pyproject.toml $(wildcard orchestration/*.py)
orchestration-package: $(VENV)/.orchestration-stamp
$(VENV)/.orchestration-stamp: $(ORCH_SOURCES) $(VENV)/.requirements-stamp
	$(PY) -m pip install -q --no-deps --no-build-isolation .
	@rm -rf build/lib build/bdist.* *.egg-info
	@touch $@

# Python bindings of the LCM messages, from the standard lcm-gen (never written by hand).
lcm-python: $(LCM_PYTHON)/.stamp
$(LCM_PYTHON)/.stamp: $(LCM_FILES) $(BUILD)/.deps-stamp
	@rm -rf $(LCM_PYTHON) && mkdir -p $(LCM_PYTHON)
	lcm-gen -p --ppath $(LCM_PYTHON) $(LCM_FILES)
	@touch $@

build: setup
	cargo build $(CARGO_FLAGS) --workspace --all-targets

# Lint: rustfmt, clippy with the workspace lints ([workspace.lints] in Cargo.toml, clippy.toml;
# warnings are errors), ruff (ruff.toml) and the SAFETY-comment check of every unsafe block
# (tests/lint/safety_comments.py). Part of `make test`. Library and binary code may not unwrap,
# expect or exceed the function length; tests and benches may (second clippy run).
CLIPPY_TEST_ALLOW := -A clippy::unwrap_used -A clippy::expect_used -A clippy::too_many_lines
lint: setup
	cargo fmt --all --check
	cargo clippy --locked --workspace --lib --bins -- -D warnings
	cargo clippy --locked --workspace --all-targets -- -D warnings $(CLIPPY_TEST_ALLOW)
	$(VENV)/bin/ruff check .
	$(PY) tests/lint/safety_comments.py

test: setup lint fmu
	cargo test $(CARGO_FLAGS) --workspace
	$(MAKE) --no-print-directory test-python

# Python tests: tests/python (cross-implementation checks), fmu/tests (fmpy) and orchestration/tests.
PY_TEST_DIRS := $(wildcard tests/python fmu/tests orchestration/tests)
test-python: setup fmu
	cargo build $(CARGO_FLAGS) -p robot_description --bin robot-description
	@if [ -n "$$(find $(PY_TEST_DIRS) -name 'test_*.py' 2>/dev/null)" ]; then \
	  PYTHONPATH=$(CURDIR)/$(LCM_PYTHON):$(CURDIR) $(PY) -m pytest -q $(PY_TEST_DIRS); \
	else echo "test-python: no Python tests yet"; fi

# The paper's experiments (orchestration/README.md): four runs into results/, report.txt at the end.
# ARGS passes options to `python -m orchestration experiments` (e.g. ARGS="--no-video").
ORCH := PYTHONPATH=$(CURDIR)/$(LCM_PYTHON):$(CURDIR) $(PY) -m orchestration
experiments: setup fmu
	cargo build $(CARGO_FLAGS) -p icub_dynamics --bin icub-dynamics -p robot_description --bin robot-description
	$(ORCH) experiments --no-build $(ARGS)

# Push sweep on Dask (SCHEDULER=ADDRESS uses an existing cluster); long, not part of `make test`.
sweep: setup fmu
	cargo build $(CARGO_FLAGS) -p icub_dynamics --bin icub-dynamics -p robot_description --bin robot-description
	$(ORCH) sweep $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(ARGS)

# Capability map on Dask (SCHEDULER=ADDRESS uses an existing cluster): bisection of the pelvis
# impulse per path x direction x gait phase x adaptation mode, into results/capability/ (~15 min here with
# 2 workers); ARGS passes options to `python -m orchestration capability`. Not part of `make test`.
capability: setup fmu
	cargo build $(CARGO_FLAGS) -p icub_dynamics --bin icub-dynamics -p robot_description --bin robot-description
	$(ORCH) capability $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(ARGS)

# The independent FMU importer (rust-fmi, crate `fmi`): reads modelDescription.xml and instantiates
# the FMU. Separate from `make test` because its first build (bindgen, zip) takes ~8 min here.
test-importer: setup fmu
	@dpkg-query -W -f='$${Status}\n' libclang-dev 2>/dev/null | grep -q '^install ok installed' || \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libclang-dev)
	cargo test $(CARGO_FLAGS) -p fmu_master --features independent-importer --test independent_importer

# `fmpy simulate` of the FMU with its start values = the paper's experiment 1 on the bundled
# simulator node (with and without adaptation, 10 s each; ~30 s). Run it in a network namespace
# without a node on the default URL.
test-fmu-experiment1: setup fmu
	FMU_EXPERIMENT1=1 PYTHONPATH=$(CURDIR)/$(LCM_PYTHON):$(CURDIR) $(PY) -m pytest -q fmu/tests/test_bundled.py \
	  -k experiment_1

bench: setup
	cargo bench --workspace

# Long decode fuzzing (13 million inputs); `make test` runs a short variant.
fuzz: setup
	cargo test $(CARGO_FLAGS) -p lcm_types --test fuzz -- --ignored --nocapture

# Lockstep under 5 % random loss for 10 min (tests/python/soak_network.py; root: ip netns, nft).
# ARGS passes options (e.g. ARGS="--minutes 2 --loss 20").
soak: setup
	cargo build $(CARGO_FLAGS) -p icub_dynamics -p walking_controller --bins
	cd tests/python && PYTHONPATH=$(CURDIR)/$(LCM_PYTHON):$(CURDIR) $(CURDIR)/$(PY) soak_network.py $(ARGS)

clean:
	cargo clean
	rm -rf $(BUILD)

# FMI 2.0 Co-Simulation FMU of the walking controller: target/fmu/WalkingController.fmu
# (modelDescription.xml generated from fmu/src/variables.rs, binaries/linux64 with the libraries a
# base Debian lacks, resources/model.urdf), and the same binary as FMI 3.0 Co-Simulation:
# target/fmu/WalkingController3.fmu. The shared library is built in its own target directory with
# the build paths remapped and no debug info (no path of this machine in the binary), RPATH
# $ORIGIN (fmu/build.rs); liblcm and GLib are bundled next to it (fmu/README.md).
FMU_DIR := target/fmu
FMU := $(FMU_DIR)/WalkingController.fmu
FMU_TARGET := target/fmu-build
FMU_SO := $(FMU_TARGET)/release/libwalking_controller_fmu.so
CARGO_HOME ?= $(HOME)/.cargo
FMU_RUSTFLAGS := --remap-path-prefix=$(CURDIR)=/walking_controller --remap-path-prefix=$(CARGO_HOME)=/cargo
FMU_BUNDLE := $(foreach l,liblcm.so.1 libglib-2.0.so.0 libpcre2-8.so.0,--bundle $(l))
# The bundled simulator node (resources/icub-dynamics, RPATH $ORIGIN) with MuJoCo and LCM, and
# the MJCF it generates from the shipped URDF (fmu/README.md, simulator.launch).
FMU_NODE := $(FMU_TARGET)/release/icub-dynamics
NODE_LIBS := libmujoco.so.2.2.2 libccd.so.2 liblodepng.so.0 libqhull_r.so.8.0 libtinyxml2.so.9 \
  liblcm.so.1 libglib-2.0.so.0 libpcre2-8.so.0
FMU_NODE_ARGS := --node $(FMU_NODE) $(foreach l,$(NODE_LIBS),--node-bundle $(l)) \
  --resource $(FMU_DIR)/model.mjcf=model.mjcf
# generationDateAndTime: the last commit's time (reproducible), else now.
FMU_DATE := $(shell git log -1 --format=%ct 2>/dev/null)
.PHONY: fmu
fmu: setup
	cargo build $(CARGO_FLAGS) -p walking_controller_fmu --bin fmu-model-description
	CARGO_TARGET_DIR=$(FMU_TARGET) RUSTFLAGS='$(FMU_RUSTFLAGS)' CARGO_PROFILE_RELEASE_DEBUG=false \
	  CARGO_PROFILE_RELEASE_STRIP=symbols cargo build $(CARGO_FLAGS) -p walking_controller_fmu --lib
	CARGO_TARGET_DIR=$(FMU_TARGET) RUSTFLAGS='$(FMU_RUSTFLAGS)' CARGO_PROFILE_RELEASE_DEBUG=false \
	  CARGO_PROFILE_RELEASE_STRIP=symbols cargo rustc $(CARGO_FLAGS) -p icub_dynamics --bin icub-dynamics -- \
	  -C 'link-arg=-Wl,-rpath,$$ORIGIN' -C link-arg=-Wl,--disable-new-dtags
	@mkdir -p $(FMU_DIR)
	$(FMU_NODE) --urdf "$$(target/release/fmu-model-description --urdf)" --print-mjcf > $(FMU_DIR)/model.mjcf
	SOURCE_DATE_EPOCH=$(FMU_DATE) target/release/fmu-model-description $(FMU_DIR)/modelDescription.xml
	$(PY) fmu/package_fmu.py --model-description $(FMU_DIR)/modelDescription.xml \
	  --binary $(FMU_SO) $(FMU_BUNDLE) $(FMU_NODE_ARGS) \
	  --urdf "$$(target/release/fmu-model-description --urdf)" --out $(FMU)
	$(VENV)/bin/fmpy validate $(FMU)
	SOURCE_DATE_EPOCH=$(FMU_DATE) target/release/fmu-model-description --fmi3 $(FMU_DIR)/modelDescription3.xml
	$(PY) fmu/package_fmu.py --fmi3 --model-description $(FMU_DIR)/modelDescription3.xml \
	  --binary $(FMU_SO) $(FMU_BUNDLE) $(FMU_NODE_ARGS) \
	  --urdf "$$(target/release/fmu-model-description --urdf)" --out $(FMU_DIR)/WalkingController3.fmu
	$(VENV)/bin/fmpy validate $(FMU_DIR)/WalkingController3.fmu
