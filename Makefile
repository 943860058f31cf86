# beobot-drake: `make run` and `make test` set everything up on a fresh machine.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: run test bench lint clean

$(STAMP): pyproject.toml scripts/ensure_system_libs.sh
	./scripts/ensure_system_libs.sh
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/beobot simulate --driver autonomous --route ATHL --frames 134:138 --out $(OUT)

# One xdist worker per core. loadfile keeps a file on one worker, so its module fixtures
# (training drives, lockstep sessions) are built once; tests/conftest.py orders the files
# longest first by the last run's times, and --no-loadscope-reorder keeps that order.
test: $(STAMP)
	$(BIN)/python -m pytest -n auto --dist loadfile --no-loadscope-reorder

bench: $(STAMP)
	$(BIN)/python -m benchmarks.run --out $(OUT)/bench.json

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) $(OUT)
