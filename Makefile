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

.PHONY: venv demo model evaluate evaluate-dev test bench bench-node soak clean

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

TRAIN_SCENARIOS := healthy_survey healthy_turns healthy_zigzag healthy_depth_changes healthy_rough healthy_combined healthy_mixed \
    $(foreach k,1 2 3 4 5 6,healthy_envelope_$(k))

# The main job on shipped defaults: a mission whose starboard fin deflects 15 deg down at
# 300 s, analyzed offline with the shipped model, then replayed at 20x through the monitor
# node over DDS (monitor, replay and echo as three processes) with a final summary.
demo: $(STAMP)
	rm -rf $(OUT)
	$(VENV)/bin/rudder-fd simulate --scenario deflection_starboard_down --seed 2 --out $(OUT)/starboard_down_15
	$(VENV)/bin/rudder-fd info $(OUT)/starboard_down_15
	$(VENV)/bin/rudder-fd analyze --bag $(OUT)/starboard_down_15 --out $(OUT)/analysis
	$(PY) -m rudder_fd.ros.demo $(OUT)/starboard_down_15 --rate 20 --out $(OUT)/dds

# The shipped default model: thirteen healthy missions of 900 s (seed 101), 500 epochs (Table 3).
model: $(STAMP)
	rm -rf build/train
	for s in $(TRAIN_SCENARIOS); do \
	    $(VENV)/bin/rudder-fd simulate --scenario $$s --duration 900 --seed 101 --out build/train/train_$$s || exit 1; \
	done
	$(VENV)/bin/rudder-fd train --vehicle sailfish210 $(foreach s,$(TRAIN_SCENARIOS),--bag build/train/train_$(s)) \
	    --out models/sailfish210.pt --epochs 500

# The README's evaluation: development and locked test sets, four vehicle variants (about
# 65-80 min on 2 cores, resumable); docs/evaluation.md is its output. `make evaluate-dev` tunes.
evaluate: $(STAMP)
	$(VENV)/bin/rudder-fd evaluate --set dev --set locked --work build/eval --out docs

evaluate-dev: $(STAMP)
	$(VENV)/bin/rudder-fd evaluate --set dev --work build/eval --out build/eval-dev

test: $(STAMP)
	$(PY) -m pytest -q test

bench: $(STAMP)
	rm -rf build/bench && $(VENV)/bin/rudder-fd simulate --duration 3600 --seed 1 --out build/bench/h1

# The monitor node over DDS: replay rates, latency, CPU at 1x, RSS over 30 min at 20x (~35 min).
bench-node: $(STAMP)
	$(PY) -m rudder_fd.bench.node_speed

# The node for 25 min at 20x (8.3 h of data) with a looped bag and a hostile burst every 3 min:
# memory growth, lost /rudder_fault changes, /diagnostics gaps, replay exit on SIGINT (~26 min).
soak: $(STAMP)
	$(PY) -m rudder_fd.bench.soak

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis *.egg-info
