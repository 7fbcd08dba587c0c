# clipft: every target sets itself up on a fresh machine (venv, pip, apt) on first use.
SHELL := /bin/bash
VENV ?= .venv
# A Python >= 3.12 (lerobot 0.6 needs it): PYTHON if given, else python3.12 where it runs (Ubuntu 24.04's
# system Python; a pyenv shim answers only when asked for a version), else pyenv's 3.12.1.
PYTHON ?= $(shell for p in python3.12 "$$(pyenv root 2>/dev/null)/versions/3.12.1/bin/python3.12"; do \
  "$$p" -c 'import sys; assert sys.version_info >= (3, 12)' >/dev/null 2>&1 && { echo "$$p"; break; }; done)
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
	@if [ ! -x $(PY) ]; then \
	  [ -n "$(PYTHON)" ] || { echo "error: no Python >= 3.12 found; install one (Ubuntu 24.04: apt install python3.12-venv; Debian 12: pyenv install 3.12, see README) or pass PYTHON=/path/to/python3.12" >&2; exit 1; }; \
	  $(PYTHON) -m venv $(VENV); \
	fi
	@$(PY) -c 'import sys; assert sys.version_info >= (3, 12)' 2>/dev/null || { echo "error: $(VENV) runs Python $$($(PY) -c 'import platform; print(platform.python_version())'); clipft needs >= 3.12: rm -rf $(VENV) and run make again" >&2; exit 1; }
	$(PY) -m pip install -q -U pip
	$(PY) -m pip install -q -c constraints.txt -e '.[dev]' -e plugins/lerobot_robot_clipft
	$(PY) -m pip check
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
	rm -rf outputs/demo outputs/demo-box .pytest_cache
