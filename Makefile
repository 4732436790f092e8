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

# The whole test command: lint, type check, then every test: the in-process ones in parallel
# (one DDS domain each), then the end-to-end ones (real processes, real-time loops) one at a
# time so that they do not starve each other of the 2 cores. No blanket reruns: a test known
# to be sensitive to machine load carries its own `flaky` mark, listed in docs/RELIABILITY.md.
test: setup
	@$(ENV) ruff check . && ruff format --check . && mypy \
	  && python -m pytest -n 2 -m 'not e2e' $(PYTEST_ARGS) \
	  && python -m pytest -m e2e $(PYTEST_ARGS)

bench: setup
	@$(ENV) jimi bench

clean:
	rm -rf build install log env.sh
