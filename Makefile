# trocar: the two entry points of the README's Quickstart.
#   make demo  - create .venv, install trocar, run the main job
#   make test  - create .venv, install trocar with its test extra, lint, type-check, run pytest

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= egl

.PHONY: demo test lint venv clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

venv: $(BIN)/python

demo: venv
	$(BIN)/python -m pip install --quiet -e .
	$(BIN)/trocar run scenarios/rp3b.toml

test: venv
	$(BIN)/python -m pip install --quiet -e ".[test]"
	$(BIN)/ruff check src tests tools examples
	$(BIN)/ruff format --check src tests tools examples
	$(BIN)/mypy
	$(BIN)/pytest -n 2 -q

lint: venv
	$(BIN)/ruff check src tests tools examples
	$(BIN)/ruff format --check src tests tools examples
	$(BIN)/mypy

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
