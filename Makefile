# MIRA: `make run` (main job) and `make test` (test suite) work on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
LOG := $(VENV)/install.log

.PHONY: install install-test browser test run paper bench lint clean

# What the main job needs (`mira` and its runtime dependencies). uv resolves and installs
# them (about 10 s on a fresh machine, pip alone about 40 s; pip is the fallback where uv cannot
# be had); their output goes to $(LOG), with one line here (and the log's tail on failure).
PIP_INSTALL = { $(BIN)/pip install --quiet uv && \
	  $(BIN)/uv pip install --python $(BIN)/python -c constraints.txt -e "$(1)" ; } \
	  || $(BIN)/pip install -c constraints.txt -e "$(1)"

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@echo "install: mira into $(VENV) (output: $(LOG))"
	@t0=$$(date +%s); $(PYTHON) -m venv $(VENV); \
	{ $(call PIP_INSTALL,.) ; } > $(LOG) 2>&1 \
	  || { tail -n 20 $(LOG); echo "install failed: see $(LOG)"; exit 1; }; \
	echo "install: done in $$(( $$(date +%s) - t0 )) s"
	@touch $(STAMP)

# The test, lint and benchmark extras (pytest, hypothesis, ruff, import-linter, dask, ompl).
install-test: $(TEST_STAMP)

$(TEST_STAMP): $(STAMP)
	@echo "install: the test extras (output: $(LOG))"
	@t0=$$(date +%s); \
	{ $(call PIP_INSTALL,.[test]) ; } >> $(LOG) 2>&1 \
	  || { tail -n 20 $(LOG); echo "install failed: see $(LOG)"; exit 1; }; \
	echo "install: test extras done in $$(( $$(date +%s) - t0 )) s"
	@touch $(TEST_STAMP)

# Headless Chromium for the report's browser test (tests/test_report.py), never needed by
# `make test` (without one that test is skipped, its reason in the summary): as root Debian's
# chromium (CI runs this first), as a user playwright's download into .venv/browsers (needs
# the internet: package registries alone do not serve a browser a user can install).
browser: install
	@if command -v chromium >/dev/null 2>&1; then echo "browser: $$(command -v chromium)"; \
	elif [ "$$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq chromium; \
	else $(BIN)/pip install --quiet playwright && \
	  PLAYWRIGHT_BROWSERS_PATH=$(VENV)/browsers $(BIN)/playwright install chromium-headless-shell \
	  || { echo "make browser: no Chromium (not root, and playwright's download failed)"; exit 1; }; fi

test: install-test
	$(BIN)/python -m pytest -rs

# The main job: Exp.9 run, validated and analysed (the headline tables; every table, note and
# figure in results/exp9/, all of it in results/exp9/report.html), each step timed.
run: install
	@t0=$$(date +%s.%N); $(BIN)/mira run exp9 && t1=$$(date +%s.%N) && \
	$(BIN)/mira validate exp9 && t2=$$(date +%s.%N) && \
	$(BIN)/mira analyze exp9 --brief && t3=$$(date +%s.%N) && \
	awk -v a=$$t0 -v b=$$t1 -v c=$$t2 -v d=$$t3 'BEGIN { printf \
	  "make run: mira run %.0f s (the first one compiles the kernels), validate %.0f s, analyze %.0f s; %.0f s after the install\n", \
	  b - a, c - b, d - c, d - a }'

paper: install
	$(BIN)/mira paper

bench: install-test
	$(BIN)/python benchmarks/run_all.py

lint: install-test
	$(BIN)/ruff check mira tests benchmarks examples
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
