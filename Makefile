# Two entry points for a fresh machine: `make demo` and `make test`.
# Each creates the virtual environment (.venv) with the exact tested set (constraints.txt) on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test lint bench clean

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[all,dev]'
	touch $@

demo: $(VENV)/.installed
	$(BIN)/alpmbd demo

lint: $(VENV)/.installed
	$(BIN)/ruff check alpmbd tests benchmarks examples studies

test: lint
	$(BIN)/pytest -n 2 --dist loadfile

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/sampler.py

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
