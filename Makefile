# Set-up and test in one command each; see README.md.
PYTHON ?= python3
VENV ?= .venv
# torch==2.13.0 resolves to the CPU build stored on the project's machines. Elsewhere,
# point it at a CPU wheel, e.g. make test TORCH="torch==2.13.0 --index-url <cpu-wheel-index>".
TORCH ?= torch==2.13.0
PYTEST_ARGS ?=
STAMP := $(VENV)/.installed

.PHONY: install smoke test lint

install: $(STAMP)

# --no-compile: Python writes the .pyc of the modules a run imports when it first imports them; compiling every
# file of Ray and torch at install time took about 35 of a fresh install's 95 s here.
$(STAMP): pyproject.toml
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --no-compile $(TORCH)
	$(VENV)/bin/python -m pip install --quiet --no-compile -e ".[test]"
	touch $@

# The two-core smoke experiment; each run gets its own experiment directory under results/.
SMOKE_NAME ?= smoke-$(shell date +%Y%m%d-%H%M%S)
smoke: $(STAMP)
	$(VENV)/bin/soc-rllib tune tune_configs/smoke.yaml --storage results --name $(SMOKE_NAME)

test: $(STAMP)
	$(VENV)/bin/python -m pytest $(PYTEST_ARGS)

# Lint and format check of the whole tree (settings in pyproject.toml, [tool.ruff]).
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
