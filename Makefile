# sweepib: every target bootstraps .venv (and installs the package) on first use.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
SCENE  ?= sweeps/scenes/peristalsis.yaml
SET    ?= --set grid.nx=128 --set grid.ny=128 --set time.periods=1
OUT    ?= results/run.nc
PRESET ?= standard
JOBS   ?= 2
BACKEND ?= loky

.PHONY: all run test sweep-wo sweep-freq bench clean-venv

all: run

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

## run one scene (small default: peristalsis, 128x128, one period)
run: $(STAMP)
	$(BIN)/sweepib run $(SCENE) $(SET) -o $(OUT)

## the unit and verification suite
test: $(STAMP)
	$(BIN)/python -m pytest -q

sweep-wo sweep-freq bench: $(STAMP)
	@echo "$@: not implemented yet" >&2; exit 1

clean-venv:
	rm -rf $(VENV)
