# Set-up and main jobs. Every target creates/reuses .venv and installs what it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
# Where the CPU build of torch comes from: empty = pip's own indexes (on the development machines a local CPU wheel of
# torch 2.13.0 answers there); elsewhere, e.g. `make test TORCH_INDEX=https://download.pytorch.org/whl/cpu`, since
# PyPI's torch for Linux is the multi-GB CUDA build.
TORCH_INDEX ?=
# The installer of everything after torch: uv (pinned, installed into the venv from the registry), which unpacks in
# parallel: the suite's packages took 13.6 s here against pip's 53.5 s, the same versions. uv reads no pip.conf, so
# torch (whose CPU wheel pip's configuration may point to) stays pip's; INSTALLER=pip uses pip throughout, e.g.
# where a private index is configured for pip alone.
INSTALLER ?= uv
UV_VERSION := 0.13.15
TORCH  := $(VENV)/.installed-torch
CORE   := $(VENV)/.installed-core
FULL   := $(VENV)/.installed-test
ifeq ($(INSTALLER),uv)
INSTALL = $(VENV)/bin/uv pip install -q --python $(PY)
else ifeq ($(INSTALLER),pip)
INSTALL = $(PY) -m pip install -q --no-compile
else
$(error INSTALLER must be uv or pip, got '$(INSTALLER)')
endif

.PHONY: venv test test-all demo bench lint clean

$(TORCH):
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(if $(filter pip,$(INSTALLER)),$(PY) -m pip install -q --upgrade pip,$(PY) -m pip install -q uv==$(UV_VERSION))
	# CPU build of torch first: an unpinned torch would pull a multi-GB CUDA build.
	$(PY) -m pip install -q --no-compile torch==2.13.0 $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))
	touch $(TORCH)

# The core package alone: what `make demo` (train, evaluate, render, validate) uses.
$(CORE): pyproject.toml $(TORCH)
	$(INSTALL) -e .
	touch $(CORE)

# Everything the suite tests: the core, [dev] (pytest, xdist, ruff, hypothesis), [ray], [warp] and [sbx], in one
# resolution.
$(FULL): pyproject.toml $(TORCH)
	$(INSTALL) -e '.[dev,ray,warp,sbx]'
	touch $(FULL) $(CORE)

venv: $(FULL)

# Bytecode. These machines set PYTHONDONTWRITEBYTECODE, so every Python process (the suite's workers and
# subprocesses, the demo's commands) would compile again each module it imports: seconds a process for torch's and
# JAX's. The targets write it instead, once, at first import, and pip does not compile site-packages at install:
# 22,500 files, most of which nothing imports (a fresh install here: 60 s with --no-compile, 134 s without).
unexport PYTHONDONTWRITEBYTECODE
# Before the suite, two processes (one per core) import what its workers and subprocesses import, the torch side and
# the JAX side (20 s from nothing here), and the second compiles the plugin's numba kernels into the user's cache
# (28 s of CPU here where that cache has none, as on a CI machine): both workers would otherwise compile the same
# modules, and the same kernels, at the same moment. A module missing from these lists is compiled by its first
# importer.
WARM = $(PY) -c "import auv_mujoco.cli, auv_mujoco.train.runner, torch._dynamo, rsl_rl, matplotlib.pyplot, pytest, \
	xdist, hypothesis" & warm=$$!; $(PY) -c "import jax, flax, optax, tensorflow_probability.substrates.jax, ray.tune, \
	mujoco_warp, scipy.stats; from auv_mujoco import hydro; hydro.available()" && wait $$warm

# The suite on one worker per core, in two tiers. `make test`, a contributor's check: every test but the `heavy`
# ones (whole pipelines, clusters, installs, kills: 15 tests, about 300 s of the suite's ~930 s of test time here).
# `make test-all`, what CI runs: everything, the heavy ones included.
PYTEST = MUJOCO_GL=egl $(PY) -m pytest -q -n auto --dist worksteal --durations=15

test: $(FULL)
	$(WARM)
	$(PYTEST) -m 'not slow and not heavy'

test-all: $(FULL)
	$(WARM)
	$(PYTEST)

# The main job on defaults: a short DDPG run on seafloor following (5 minutes of wall clock, with progress lines),
# then the released paper-001 policy (trained to the criterion), the PID baseline and the short run evaluated on
# the same held-out seeds and printed side by side, plots, and a video of the released policy, in demo/.
DEMO_MINUTES ?= 5
DEMO_TASK    := seafloor_following/fast
RELEASED     := experiments/policies/paper001-ddpg-100-50-25-fast-s3
demo: $(CORE)
	mkdir -p demo
	$(VENV)/bin/auv-mujoco list
	rm -rf demo/run
	$(VENV)/bin/auv-mujoco train $(DEMO_TASK) --out demo/run --max-minutes $(DEMO_MINUTES)
	$(VENV)/bin/auv-mujoco evaluate demo/run --episodes 3 --json demo/eval_run.json --plots demo/plots_run
	$(VENV)/bin/auv-mujoco evaluate $(RELEASED) --episodes 3 --json demo/eval_released.json \
		--plots demo/plots_released
	$(VENV)/bin/auv-mujoco evaluate --policy pid --task $(DEMO_TASK) --episodes 3 --json demo/eval_pid.json \
		--plots demo/plots_pid
	$(VENV)/bin/auv-mujoco compare demo/eval_released.json demo/eval_pid.json demo/eval_run.json
	$(VENV)/bin/auv-mujoco render --task $(DEMO_TASK) --policy $(RELEASED) --seconds 60 \
		--out demo/seafloor_ddpg.mp4 --overlay
	$(VENV)/bin/auv-mujoco validate nps_auv --json demo/validate_nps_auv.json --plot demo/validate_nps_auv.png
	@echo "demo/ holds: run/ (the $(DEMO_MINUTES)-minute run), eval_*.json, plots_*/, seafloor_ddpg.mp4 (the released policy), validate_nps_auv.*"

# make bench BACKEND=warp [DEVICE=cuda:0]: the MuJoCo Warp backend's steps/s against the number of worlds
# make bench BEFORE=/path/to/python: the previous code's one-env figures (an install of it) beside this code's
BACKEND ?= cpu
DEVICE ?= cpu
BEFORE ?=
bench: $(FULL)
	MUJOCO_GL=egl $(PY) benchmarks/run_all.py --backend $(BACKEND) --device $(DEVICE) $(if $(BEFORE),--before $(BEFORE))

lint: $(FULL)
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) build dist *.egg-info
