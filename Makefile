# Set-up and main jobs. Every target creates/reuses .venv and installs what it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv test demo bench lint clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# CPU build of torch first: an unpinned torch would pull a multi-GB CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev,ray]'
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest -q

# The main job on defaults: a short DDPG run on seafloor following (5 minutes of wall clock), evaluated against
# the PID baseline on held-out seeds, with plots and a video of the trained policy in demo/.
DEMO_MINUTES ?= 5
demo: $(STAMP)
	mkdir -p demo
	$(VENV)/bin/auv-mujoco list
	rm -rf demo/run
	$(VENV)/bin/auv-mujoco train seafloor_following/paper --out demo/run --max-minutes $(DEMO_MINUTES) --no-progress
	$(VENV)/bin/auv-mujoco evaluate demo/run --episodes 3 --json demo/eval_ddpg.json --plots demo/plots_ddpg
	$(VENV)/bin/auv-mujoco evaluate --policy pid --task seafloor_following/paper --episodes 3 \
		--json demo/eval_pid.json --plots demo/plots_pid
	$(VENV)/bin/auv-mujoco render --task seafloor_following/paper --policy demo/run --seconds 60 \
		--out demo/seafloor_ddpg.mp4 --overlay
	$(VENV)/bin/auv-mujoco validate nps_auv --json demo/validate_nps_auv.json --plot demo/validate_nps_auv.png
	@echo "demo/ holds: run/ (checkpoints, logs), eval_*.json, plots_*/, seafloor_ddpg.mp4, validate_nps_auv.*"

bench: $(STAMP)
	MUJOCO_GL=egl $(PY) benchmarks/run_all.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) build dist *.egg-info
