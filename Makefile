# The two README commands: `make demo` (the main job) and `make test`. Both create .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export HF_HUB_OFFLINE := 1
export MUJOCO_GL ?= egl

.PHONY: install demo test test-fast test-lerobot-0.6 test-cross-version lint bench bench-learning recipe reproduce clean
PRESET ?= smoke

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# Collect two minutes of play (both cameras), then a picture of the desk and a video of expert rollouts.
demo: $(STAMP)
	$(BIN)/lerobot-lfp collect play --minutes 2 --episode-minutes 1 --seed 0 --root outputs/demo/play --resume
	$(BIN)/lerobot-lfp render --out outputs/demo

# The test tiers (docs/development.md). Each runs in TEST_WORKERS pytest-xdist workers, a test file per worker
# (its module fixtures built once), and fails every test still to start once it is past its deadline (seconds):
#   test-fast  every unit and in-process test (no console scripts, not slow): at most 5 min on 2 cores
#   test       the whole suite on the installed LeRobot: at most 20 min on 2 cores
TEST_WORKERS ?= 2
FAST_DEADLINE ?= 480
TEST_DEADLINE ?= 1800
PYTEST_ARGS ?=
XDIST = -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder
# Files in this order, each to the next free worker: the longest file of the tier first (the smoke study in
# `test`, the policies' in-process training in `test-fast`), then a short one (xdist hands each worker two files at
# the start, so the second waits behind the first), then the rest. pytest keeps the order of the files it is given;
# a folder after a file would sort the file back in its place.
ordered = $(1) $(filter-out $(1),$(sort $(wildcard tests/test_*.py)))
TEST_FILES = $(call ordered,tests/test_study.py tests/test_configs.py)
FAST_FILES = $(call ordered,tests/test_policies.py tests/test_configs.py)

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST) -m "not e2e and not slow" --deadline=$(FAST_DEADLINE) $(PYTEST_ARGS) \
		$(FAST_FILES)

test: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST) --deadline=$(TEST_DEADLINE) $(PYTEST_ARGS) $(TEST_FILES)

# The suite against LeRobot 0.6.x on Python 3.13, in a Debian 13 root that .ci/lerobot-0.6.sh builds once
# (debootstrap, then pip; cached in ~/.cache/lerobot_lfp/lerobot-0.6). Needs root: chroot and bind mounts.
# The whole smoke study runs in `make test`; here its version-sensitive jobs only (`-m "not study_whole"`).
test-lerobot-0.6:
	.ci/lerobot-0.6.sh python -m pytest -q $(XDIST) -m "not study_whole" --deadline=$(TEST_DEADLINE) \
		$(PYTEST_ARGS) $(TEST_FILES)

# Data and checkpoints written under one LeRobot and read under the other, and one checkpoint's actions on the same
# observation under both (tests/test_cross_version.py; needs the 0.6 root, so root). Skipped in the two suites.
test-cross-version: $(STAMP)
	LFP_CROSS_VERSION=1 $(BIN)/python -m pytest -q --deadline=$(TEST_DEADLINE) $(PYTEST_ARGS) tests/test_cross_version.py

lint: $(STAMP)
	$(BIN)/ruff check lerobot_lfp lerobot_policy_lfp tests benchmarks

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_env.py
	$(BIN)/python benchmarks/playground_report.py

# Validation success per CPU-minute at small budgets (about 25 min): the README's `learning` table.
bench-learning: $(STAMP)
	$(BIN)/python benchmarks/bench_learning.py

# Every recipe trial of results/recipe/README.md (about 2 h), then its table.
recipe: $(STAMP)
	PY=$(BIN)/python bash benchmarks/recipe_all.sh
	$(BIN)/python benchmarks/recipe_report.py

# The paper's study: `make reproduce PRESET=state` (sized for under 2.5 h on 2 CPU cores) writes results/state/.
reproduce: $(STAMP)
	$(BIN)/lerobot-lfp reproduce --preset $(PRESET)

clean:
	rm -rf outputs
