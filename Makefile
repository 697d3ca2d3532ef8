# Two commands do all the set-up on a fresh machine:
#   make eval   — create .venv if missing, install, run the main job: the analytic controller's evaluation (vkc-eval all)
#   make test   — create .venv if missing, install with test extras, run the whole test suite
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(VENV)/bin/pip
export MUJOCO_GL ?= egl

.PHONY: eval test test-fast lint bench install install-test sysdeps clean

sysdeps:
	@bash scripts/system-deps.sh

$(VENV)/bin/activate:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

# torch==2.13.0 first: that version is a CPU build on this machine's disk; anything else pulls CUDA.
$(VENV)/.installed-test: pyproject.toml | $(VENV)/bin/activate
	$(PIP) install --quiet torch==2.13.0
	$(PIP) install --quiet -e ".[train,search,test,dev,video]"
	touch $@ $(VENV)/.installed

$(VENV)/.installed: pyproject.toml | $(VENV)/bin/activate
	$(PIP) install --quiet -e .
	touch $@

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

eval: $(VENV)/.installed sysdeps
	$(PY) -m vkc_gym.scene_check --out results
	$(PY) -m evaluation all --out results

test: $(VENV)/.installed-test sysdeps
	$(VENV)/bin/ruff check --quiet .
	$(PY) -m pytest -q

test-fast: $(VENV)/.installed-test
	$(PY) -m pytest -q -m "not slow"

# Speed figures quoted in the README (run on an otherwise idle machine).
bench: $(VENV)/.installed-test
	$(PY) -m controller.bench
	$(PY) -m vkc_gym.bench
	$(PY) -m training.bench

lint: $(VENV)/.installed-test
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

clean:
	rm -rf $(VENV) results build *.egg-info
