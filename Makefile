# Two commands do all the set-up on a fresh machine:
#   make eval   — create .venv if missing, install, run the main job: the analytic controller's evaluation (vkc-eval all)
#                 with the shipped residual policy's row in table-carry (training/shipped/table_carry_residual)
#   make test   — create .venv if missing, install with test extras, run the whole test suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(VENV)/bin/pip
export MUJOCO_GL ?= egl

# the trained TableCarry residual in the repository (python -m training.ship; docs/residual.md)
SHIPPED_POLICY := training/shipped/table_carry_residual

.PHONY: eval eval-tiago test test-fast lint bench install install-test check-install sysdeps clean
.PHONY: docs docs-check

sysdeps:
	@PYTHON=$(PYTHON) bash scripts/system-deps.sh

# sysdeps first: on a bare Debian machine python3 makes no venv without python3-venv
$(VENV)/bin/activate: | sysdeps
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

# The compiled controller core (controller._core, setup.py + CMakeLists.txt) is built at install time from the
# environment's own pin, osqp and eiquadprog wheels: their packages and the build tools go in first, then the package is
# installed without build isolation. Without g++/cmake the install still succeeds (the Python backend runs).
CORE_SOURCES := setup.py CMakeLists.txt $(wildcard native/*.cpp native/*.hpp native/osqp_shim/*)
BUILD_DEPS   := "setuptools>=77" wheel "nanobind>=2.0" "pin>=3.0" "osqp>=1.0" "eiquadprog>=1.3" cmeel-eigen \
                cmeel-urdfdom-headers

# torch==2.13.0 first: on this project's machines that version is a CPU build on disk (anything else pulls CUDA).
# Elsewhere PyPI's Linux torch is a CUDA build of several GB: point pip at the PyTorch project's CPU wheel index,
#   make eval TORCH_PIP_ARGS="--index-url <that index>"
TORCH_PIP_ARGS ?=
$(VENV)/.installed-test: pyproject.toml $(CORE_SOURCES) | $(VENV)/bin/activate sysdeps
	$(PIP) install --quiet torch==2.13.0 $(TORCH_PIP_ARGS)
	$(PIP) install --quiet $(BUILD_DEPS)
	$(PIP) install --quiet -e ".[train,search,test,dev,video]" --no-build-isolation
	$(PY) -m controller.native || true
	touch $@ $(VENV)/.installed

# The train extra (torch, SB3) too: make eval loads the shipped residual policy.
$(VENV)/.installed: pyproject.toml $(CORE_SOURCES) | $(VENV)/bin/activate sysdeps
	$(PIP) install --quiet torch==2.13.0 $(TORCH_PIP_ARGS)
	$(PIP) install --quiet $(BUILD_DEPS)
	$(PIP) install --quiet -e ".[train]" --no-build-isolation
	$(PY) -m controller.native || true
	touch $@

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

eval: $(VENV)/.installed sysdeps
	$(PY) -m vkc_gym.scene_check --out results
	$(PY) -m evaluation all --out results --policy $(SHIPPED_POLICY)

# TIAGo++ beside the PR2 (results/tiago_dual, a section of results/report.md): not in `make eval`, whose time it
# would about double (its experiments cost about what the PR2's do: Lissajous 532 s against 492 s side by side).
eval-tiago: $(VENV)/.installed sysdeps
	$(PY) -m evaluation all --robot tiago_dual --out results/tiago_dual
	$(PY) -m evaluation report --out results

# the suite in PYTEST_WORKERS processes (pytest-xdist), each test file whole in one of them (its module fixtures,
# such as the recorded replay episodes, made once): 381 s against 627 s in one process on the 2-core machine
PYTEST_WORKERS ?= 2
test: $(VENV)/.installed-test sysdeps
	$(VENV)/bin/ruff check --quiet .
	$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile

# What CI adds to `make test`: a virtual environment created from nothing with exactly `make eval`'s install (no
# test, dev or video extra), in which every module imports, every env id makes for both robots, each experiment runs
# shortened and the compiled core runs (scripts/check_install.py). The folder is removed afterwards.
check-install: sysdeps
	@d=$$(mktemp -d) && trap 'rm -rf "$$d"' EXIT && \
	  $(MAKE) --no-print-directory install VENV=$$d/venv && \
	  $$d/venv/bin/python scripts/check_install.py --require-compiled

test-fast: $(VENV)/.installed-test
	$(PY) -m pytest -q -m "not slow" -n $(PYTEST_WORKERS) --dist loadfile

# Speed figures quoted in docs/benchmarks.md (run on an otherwise idle machine).
bench: $(VENV)/.installed-test
	$(PY) -m controller.bench
	$(PY) -m vkc_gym.bench
	$(PY) -m training.bench

# The docs site (docs/: Sphinx, furo, myst-parser), built from nothing (a fresh folder: viewcode keeps a source
# page it finds newer than its module, stale links included) with warnings as errors
# into docs/_build/html; the env pages and the API reference are generated from the code at build time. It imports
# every module (autodoc), so it builds in the test environment, with the docs extra's packages added (installed
# from pyproject.toml's list, without reinstalling the package).
DOCS_HTML := docs/_build/html
$(VENV)/.installed-docs: pyproject.toml | $(VENV)/.installed-test
	$(PY) scripts/extra_requirements.py docs > $(VENV)/docs-requirements.txt
	$(PIP) install --quiet -r $(VENV)/docs-requirements.txt
	touch $@

docs: $(VENV)/.installed-docs
	rm -rf $(DOCS_HTML)
	$(PY) -m sphinx -b html -E -W --keep-going -q docs $(DOCS_HTML)
	@echo "docs: $(DOCS_HTML)/index.html"

# The built site as a reader sees it: 0 broken internal links or images, and screenshots of the index and of an env
# page by headless Chromium (docs/_build/screenshots/; scripts/docs-deps.sh installs Debian's chromium if missing).
docs-check: docs
	@bash scripts/docs-deps.sh
	$(PY) scripts/check_docs.py $(DOCS_HTML)

lint: $(VENV)/.installed-test
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

clean:
	rm -rf $(VENV) results build *.egg-info controller/_core*.so controller/_core_build.json docs/_build docs/_generated
