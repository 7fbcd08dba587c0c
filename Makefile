# clipft: every target sets itself up on a fresh machine (venv, pip, apt) on first use.
SHELL := /bin/bash
VENV ?= .venv
PYTHON_VERSION ?= python3.11
PY := $(VENV)/bin/python
STAMP := $(VENV)/.clipft-installed-$(shell cat constraints.txt pyproject.toml plugins/*/pyproject.toml | cksum | cut -d' ' -f1)
EGL_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1
export MUJOCO_GL ?= egl
export HF_HUB_OFFLINE ?= 1
export TOKENIZERS_PARALLELISM ?= false

.PHONY: install demo test test-fast faults bench lint format clean

install: $(STAMP)

$(STAMP): constraints.txt pyproject.toml plugins/lerobot_robot_clipft/pyproject.toml
	@missing=""; for p in $(EGL_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing EGL for headless MuJoCo rendering:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq $$missing; \
	fi
	@[ -x $(PY) ] || $(PYTHON_VERSION) -m venv $(VENV)
	$(PY) -m pip install -q -U pip
	$(PY) -m pip install -q -c constraints.txt torch torchvision
	$(PY) -m pip install -q -c constraints.txt -e '.[dev]'
	$(PY) -m pip install -q --no-deps -c constraints.txt lerobot
	$(PY) -m pip install -q --no-deps -e plugins/lerobot_robot_clipft
	@rm -f $(VENV)/.clipft-installed-*
	@touch $@

demo: install
	$(VENV)/bin/clipft demo

test: install
	$(PY) -m pytest -q

test-fast: install
	$(PY) -m pytest -q -m "not metaworld"

# kill -9 collect, train and eval at random moments, then aimed at episode saves, checkpoint writes
# and record appends; resume, compare with uninterrupted runs (~25 min)
faults: install
	$(PY) scripts/fault_injection.py --kills 3
	$(PY) scripts/fault_injection.py --aim window --only collect --only train --only eval --kills 3

bench: install
	$(VENV)/bin/clipft bench collect
	$(VENV)/bin/clipft bench train
	$(VENV)/bin/clipft bench eval
	$(VENV)/bin/clipft bench ppo
	$(VENV)/bin/clipft bench score

lint: install
	$(VENV)/bin/ruff check clipft tests
	$(VENV)/bin/ruff format --check clipft tests

format: install
	$(VENV)/bin/ruff format clipft tests
	$(VENV)/bin/ruff check --fix clipft tests

clean:
	rm -rf outputs/demo .pytest_cache
