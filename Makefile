# mgrs-design: two commands do everything on a fresh machine:
#   make designs   # create .venv, install, regenerate every design and its certificate, validate it
#   make test      # create .venv if needed, install, run the tests
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
PYTEST_ARGS ?=
# Small dense matrices on a shared 2-core machine: threaded BLAS only adds noise and overhead.
export OPENBLAS_NUM_THREADS ?= 1
# No BLAS kernel pin: OpenBLAS picks its kernels by CPU and the last digits of a design follow
# them; `check --rebuild` and `design` compare designs by equivalence (mgrs_design/certification/equivalence.py),
# not by bytes, so every CPU passes. `make test-kernels` runs the suite under other kernel sets.

.PHONY: venv designs test test-all test-kernels bench check docs sim-figures lint clean sync-template lock \
        browser

# Every dependency at the version and hash of requirements.lock (the versions the committed
# designs were made with), then the package itself without resolving anything again. Upgrading
# is `make lock` and a commit that shows `check --rebuild` still passes.
$(STAMP): pyproject.toml requirements.lock
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --require-hashes --only-binary :all: -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $(STAMP)

# Re-resolve requirements.lock from pyproject.toml (the newest versions its ranges allow, every
# file's sha256), with pip-tools in a throw-away environment: a deliberate upgrade.
lock:
	rm -rf build/lock-env && $(PYTHON) -m venv build/lock-env
	build/lock-env/bin/python -m pip install --quiet pip-tools==7.7.0
	build/lock-env/bin/pip-compile --quiet --upgrade --extra dev --generate-hashes --allow-unsafe \
	  --strip-extras --no-emit-find-links -o requirements.lock pyproject.toml

venv: $(STAMP)

designs: venv
	$(BIN)/mgrs-design design all
	$(BIN)/mgrs-design certify all
	$(BIN)/mgrs-design check
	$(BIN)/mgrs-design simulate --hours 8 --seed 0 --controller json
	$(BIN)/mgrs-design simulate --hours 8 --seed 0 --controller c

# The tuning page's browser tests drive the system's headless Chromium (tests/browser.py):
# Debian's chromium package, installed here where it is missing (Playwright's own browser
# download needs a network the project does not assume). MGRS_CHROMIUM names another binary.
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
browser:
	@if [ -n "$$MGRS_CHROMIUM" ] || command -v chromium >/dev/null 2>&1; then :; else \
	  echo "installing Debian's chromium for the browser tests"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq \
	    --no-install-recommends chromium > /dev/null; fi

test: venv browser
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -m "not slow" -q $(PYTEST_ARGS)
	$(BIN)/mgrs-design check --rebuild

test-all: venv browser
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q $(PYTEST_ARGS)
	$(BIN)/mgrs-design check --rebuild

# The whole suite again under other CPUs' floating-point kernels on this machine (each set
# the CPU supports): OpenBLAS's kernel sets, then NumPy without its optional SIMD paths. The
# designs must stay equivalent and every test pass (tests/test_other_cpu_kernels.py runs the
# design/check part of this inside `make test`).
KERNEL_SETS ?= SkylakeX Haswell Sandybridge Prescott
test-kernels: venv
	@set -e; for k in $(KERNEL_SETS); do echo "== OPENBLAS_CORETYPE=$$k"; \
	  OPENBLAS_CORETYPE=$$k $(MAKE) --no-print-directory test; done
	@echo "== NPY_DISABLE_CPU_FEATURES (NumPy's optional SIMD paths off)"
	NPY_DISABLE_CPU_FEATURES="$$($(BIN)/python -c 'from numpy._core._multiarray_umath import __cpu_dispatch__ as d; print(" ".join(d))')" \
	  $(MAKE) --no-print-directory test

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
	@# every loop meets every requirement and is certified: exit 0 (1 would be a finding, 2 an error)
	$(BIN)/mgrs-design mc --loop all --samples 10000 --seed 0 --jobs 2 --search --out build/mc
	cp build/mc/*/mc_*.png docs/figures/

# The validation figures of docs/validation.md, from the current simulator: the 8 h seed-0
# run of the JSON controllers (docs/figures/sim_*.png), the 8 h seed-0 environment
# attribution, one run per term switched off (docs/figures/attribution_*.png), and the 1 h
# seed-0 noise budget (docs/figures/budget_*.png). Same designs and truth: the same bytes.
sim-figures: venv
	$(BIN)/mgrs-design simulate --hours 8 --seed 0 --controller json --out build/sim
	cp build/sim/json/sim_*.png docs/figures/
	$(BIN)/mgrs-design simulate --hours 8 --seed 0 --controller json --attribute-environment --out build/sim > /dev/null
	cp build/sim/json_attribution/attribution_*.png docs/figures/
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
