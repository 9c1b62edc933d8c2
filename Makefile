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
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest -q

demo: $(STAMP)
	mkdir -p demo
	$(VENV)/bin/auv-mujoco list
	$(VENV)/bin/auv-mujoco validate nps_auv --json demo/validate_nps_auv.json --plot demo/validate_nps_auv.png
	$(VENV)/bin/auv-mujoco validate eca_a9 --json demo/validate_eca_a9.json --plot demo/validate_eca_a9.png

bench: $(STAMP)
	$(PY) benchmarks/bench_hydro.py
	$(PY) benchmarks/bench_sonar.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) build dist *.egg-info
