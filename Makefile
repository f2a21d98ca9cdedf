# gpr-loc: the two commands a newcomer needs.
#   make demo   set up .venv (once), then run the main job
#   make test   set up .venv (once), then run the test suite
# Set-up is incremental: each step reruns only when its inputs changed.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check
PKGS   := src/gpr_common src/gpr_preproc src/gpr_saliency src/gpr_odom src/gpr_fusion .
MSGS   := $(wildcard src/gpr_msgs/msg/*.msg src/vendor/*/msg/*.msg src/gpr_msgs/CMakeLists.txt src/gpr_msgs/package.xml src/vendor/*/CMakeLists.txt)
PYTEST_ARGS ?=

.PHONY: setup test demo train reliability lint clean
.DEFAULT_GOAL := test

setup: $(VENV)/.stamp-packages

$(PY):
	@$(PYTHON) -c 'import sys; v = sys.version_info[:2]; sys.exit(0 if (3, 10) <= v <= (3, 12) else \
	  "gpr-loc needs Python 3.10-3.12 (the ros-jazzy wheels exist for those); got %d.%d: set PYTHON=python3.11" % v)'
	$(PYTHON) -m venv $(VENV)

$(VENV)/.stamp-requirements: requirements.txt | $(PY)
	$(PIP) install -q -r requirements.txt
	@touch $@

$(VENV)/.stamp-msgs: $(MSGS) scripts/build_msgs.sh $(VENV)/.stamp-requirements
	scripts/build_msgs.sh $(VENV)
	@touch $@

$(VENV)/.stamp-packages: $(wildcard src/*/setup.py) pyproject.toml $(VENV)/.stamp-msgs
	$(PIP) install -q --no-deps --no-build-isolation $(foreach p,$(PKGS),-e $(p))
	@touch $@

test: setup
	@$(PY) -m pytest $(PYTEST_ARGS); rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests: failing" >&2; fi; exit $$rc

demo: setup
	$(VENV)/bin/gpr-loc demo

# Regenerate the shipped weights in order (benchmark train split, generated into data/benchmark when
# missing): GPR-OdomNet first, then HVS-Net and its ablations, whose labels come from the odometry errors,
# then the odometry's reading stretch on the pairs that gate keeps. Two torch threads: nothing else runs meanwhile.
train: setup
	@start=$$(date +%s); $(VENV)/bin/gpr-loc train odom --threads 2 && $(VENV)/bin/gpr-loc train saliency --threads 2 \
	  && $(VENV)/bin/gpr-loc train stretch --threads 2; \
	  rc=$$?; \
	  echo "make train: every shipped weight regenerated in $$(( $$(date +%s) - start )) s (exit $$rc)"; exit $$rc

# The reliability suite (also part of `make test`), recorded: what was tried, how often, what survived,
# rendered into the README's reliability table.
reliability: setup
	@GPR_LOC_RELIABILITY_JSON=results/reliability/summary.json $(PY) -m pytest test/reliability $(PYTEST_ARGS); \
	  rc=$$?; $(PY) -m gpr_loc.reliability README.md || rc=1; exit $$rc

lint: setup
	$(VENV)/bin/python -m ruff check src tools test analyses

clean:
	rm -rf build results
