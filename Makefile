# MIRA: `make run` (main job) and `make test` (test suite) work on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install browser test run paper bench lint clean

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'
	touch $(STAMP)

# Headless Chromium for the report's browser test (tests/test_report.py), from Debian.
browser:
	@command -v chromium >/dev/null 2>&1 || (apt-get update -qq && apt-get install -y -qq chromium)

test: install browser
	$(BIN)/python -m pytest

run: install
	$(BIN)/mira run exp9
	$(BIN)/mira validate exp9
	$(BIN)/mira analyze exp9

paper: install
	$(BIN)/mira paper

bench: install
	$(BIN)/python benchmarks/run_all.py

lint: install
	$(BIN)/ruff check mira tests benchmarks examples
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
