# rudder_fd — setup, demo and tests on a fresh machine.
#   make demo   creates .venv, installs everything, runs the main job on shipped defaults
#   make test   creates .venv if needed and runs the whole test suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
STAMP  := $(VENV)/.installed
OUT    ?= build/demo

export AMENT_PREFIX_PATH := $(CURDIR)/$(VENV)
export PYTHONWARNINGS := ignore::DeprecationWarning:torch.jit

.PHONY: venv demo test bench clean

venv: $(STAMP)

# torch==2.13.0 is pinned: it is the CPU build on this kind of machine; others pull CUDA.
# setuptools>=70.1 ships bdist_wheel, which the --no-build-isolation editable install needs
# (a fresh venv may come with an older setuptools and no wheel package).
$(STAMP): setup.py setup.cfg requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip 'setuptools>=70.1'
	$(PIP) install --quiet -r requirements.txt
	$(PIP) install --quiet --no-deps --no-build-isolation -e .
	touch $@

demo: $(STAMP)
	rm -rf $(OUT)
	$(VENV)/bin/rudder-fd simulate --scenario healthy_survey --duration 600 --seed 1 --out $(OUT)/healthy_survey
	$(VENV)/bin/rudder-fd simulate --scenario healthy_survey --duration 600 --seed 2 \
	    --fault starboard:deflection:-15@300 --out $(OUT)/starboard_down_15
	$(VENV)/bin/rudder-fd info $(OUT)/starboard_down_15

test: $(STAMP)
	$(PY) -m pytest -q test

bench: $(STAMP)
	rm -rf build/bench && $(VENV)/bin/rudder-fd simulate --duration 3600 --seed 1 --out build/bench/h1

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis *.egg-info
