# beobot-drake: `make run` and `make test` set everything up on a fresh machine.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: run test bench soak replay-check lint clean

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

bench: $(STAMP) replay-check
	$(BIN)/python -m benchmarks.run --out $(OUT)/bench.json

# Issue 14 §5, not in `make test`: the 10 km soak (full-route laps cycling LIBR, PROF, ATHL,
# the paper's 10.11 km; hours of wall time) must finish every lap with no error and flat
# memory (RSS per lap in OUT/soak/soak.json); the crowd stress runs laps in twice Table I's
# high-crowd density and must end with 0 at-fault collisions (the robot may wait).
soak: $(STAMP)
	$(BIN)/beobot soak --distance 10000 --no-progress --out $(OUT)/soak
	$(BIN)/beobot soak --distance 1500 --crowd-factor 2 --no-progress --out $(OUT)/crowd_stress

# The Meshcat replay opened in a real browser (Debian's Chromium, installed here if
# missing: about 75 s, too long for every CI run) must show the campus and the robot.
replay-check: $(STAMP)
	command -v chromium >/dev/null || (apt-get update -q && apt-get install -y -q chromium)
	$(BIN)/beobot simulate --driver manual --set manual_driver.localize=false \
		--set station.camera.enabled=false --duration 5 --no-progress \
		--record $(OUT)/replay.html --out $(OUT)/replay_run > /dev/null
	$(BIN)/python scripts/check_replay_browser.py $(OUT)/replay.html --png $(OUT)/replay.png

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) $(OUT)
