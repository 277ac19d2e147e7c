# mgrs-design: two commands do everything on a fresh machine:
#   make designs   # create .venv, install, regenerate every design, validate it
#   make test      # create .venv if needed, install, run the tests
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
PYTEST_ARGS ?=
# Small dense matrices on a shared 2-core machine: threaded BLAS only adds noise and overhead.
export OPENBLAS_NUM_THREADS ?= 1
# The same BLAS kernels on every x86-64 machine with AVX2: OpenBLAS picks its kernels by CPU
# (AVX-512 ones on a Skylake-X, others on a Zen), and the last digits of a design, so its bytes,
# follow them (measured: gamma of roll/yaw 9.7e-6 apart between two machines). With one kernel
# set `make designs` and `check --rebuild` give the same bytes everywhere (x86-64 only; other
# machines keep OpenBLAS's own choice).
ifeq ($(shell uname -m),x86_64)
export OPENBLAS_CORETYPE ?= Haswell
endif

.PHONY: venv designs test test-all bench check docs sim-figures lint clean sync-template

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

venv: $(STAMP)

designs: venv
	$(BIN)/mgrs-design design all
	$(BIN)/mgrs-design check
	$(BIN)/mgrs-design simulate --hours 8 --seed 0 --controller json
	$(BIN)/mgrs-design simulate --hours 8 --seed 0 --controller c

test: venv
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -m "not slow" -q $(PYTEST_ARGS)
	$(BIN)/mgrs-design check --rebuild

test-all: venv
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q $(PYTEST_ARGS)
	$(BIN)/mgrs-design check --rebuild

bench: venv
	@set -e; for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b; done

check: venv
	$(BIN)/mgrs-design check

docs: venv sim-figures
	$(BIN)/mgrs-design figures --out build/figures
	cp build/figures/*.png docs/figures/
	$(BIN)/mgrs-design allocate --figure docs/figures/thrusters_layout.png > /dev/null
	@# build/mc/<loop>/ of versions that drew mc_<loop>.png outside the set's manifest holds a
	@# file mc may not replace (docs/export.md, "Output folders"): this target starts afresh
	rm -rf build/mc
	@# exit 1 is the documented outcome (not every sample meets every requirement); 2 is an error
	$(BIN)/mgrs-design mc --loop all --samples 10000 --seed 0 --jobs 2 --search --out build/mc || test $$? -eq 1
	cp build/mc/*/mc_*.png docs/figures/

# The validation figures of docs/validation.md, from the current simulator: the 8 h seed-0
# run of the JSON controllers (docs/figures/sim_*.png) and the 1 h seed-0 noise budget
# (docs/figures/budget_*.png). Same designs and truth: the same bytes.
sim-figures: venv
	$(BIN)/mgrs-design simulate --hours 8 --seed 0 --controller json --out build/sim
	cp build/sim/json/sim_*.png docs/figures/
	$(BIN)/mgrs-design budget --hours 1 --seed 0 --out build/budget
	cp build/budget/budget_*.png docs/figures/

# The template of `mgrs-design init` carries copies of weights/*.toml (a wheel has no
# repository); tests/test_project_init.py fails until they are byte-identical again.
sync-template:
	rm -f mgrs_design/data/project/weights/*.toml
	cp weights/*.toml mgrs_design/data/project/weights/

lint: venv
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
	find . -name __pycache__ -prune -exec rm -rf {} +
