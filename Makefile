# Two commands do all set-up on a fresh machine (see README):
#   make demo   creates .venv, installs sracomp, runs the comparison on built-in defaults
#   make test   creates .venv if needed, installs the test extras, runs ruff and the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

demo: $(VENV)/.installed
	$(BIN)/sracomp compare --presets ud,lr,fb,random3d --methods none,nbm,rjm,oracle \
		--conditions paper,datasheet --out runs/demo

lint: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks

test: lint
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) runs build src/*.egg-info .pytest_cache
