PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev
DOCS_STAMP := $(VENV)/.installed-docs

.PHONY: demo test lint bench docs clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

# the install compiles the numba kernels once (evenergy warmup), so that no command meets the compile
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install -q -e '.[test]'
	$(BIN)/evenergy warmup
	touch $(STAMP)

$(DEV_STAMP): $(STAMP)
	$(BIN)/pip install -q -e '.[dev]'
	touch $(DEV_STAMP)

$(DOCS_STAMP): $(STAMP)
	$(BIN)/pip install -q -e '.[docs]'
	touch $(DOCS_STAMP)

demo: $(STAMP)
	$(BIN)/evenergy reproduce --out results

test: $(STAMP)
	$(BIN)/python -m pytest -q

# the checks .ci/run makes before the tests (the same as the pre-commit hooks)
lint: $(DEV_STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy src

bench: $(STAMP)
	-$(BIN)/pip install -q -e '.[bench]'
	$(BIN)/python benchmarks/run_all.py

# the documentation into docs/_build/html: warnings are errors (-n: every cross-reference resolves), the
# tutorials run as part of the build
docs: $(DOCS_STAMP)
	rm -rf docs/_build docs/api docs/tutorials
	MPLBACKEND=Agg $(BIN)/python -m sphinx -b html -n -W --keep-going -j 1 docs docs/_build/html

clean:
	rm -rf $(VENV) results .pytest_cache docs/_build docs/api docs/tutorials
