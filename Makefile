# JIMI workspace. `make demo` and `make test` bootstrap everything they need (make setup).
SHELL := /bin/bash
ENV := source env.sh &&
PYTEST_ARGS ?=

.PHONY: setup demo test lint typecheck unit bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	@$(ENV) jimi demo

lint: setup
	@$(ENV) ruff check . && ruff format --check .

typecheck: setup
	@$(ENV) mypy

unit: setup
	@$(ENV) python -m pytest $(PYTEST_ARGS)

# The whole test command: lint, type check, then every test (in parallel, one DDS domain each).
test: setup
	@$(ENV) ruff check . && ruff format --check . && mypy && python -m pytest -n 2 $(PYTEST_ARGS)

bench: setup
	@$(ENV) jimi bench

clean:
	rm -rf build install log env.sh
