# The two README commands: `make demo` (the main job) and `make test`. Both create .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export HF_HUB_OFFLINE := 1
export MUJOCO_GL ?= egl

.PHONY: install demo test test-lerobot-0.6 lint bench bench-learning recipe reproduce clean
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

test: $(STAMP)
	$(BIN)/python -m pytest -q

# The same suite against LeRobot 0.6.x on Python 3.13, in a Debian 13 root that .ci/lerobot-0.6.sh builds once
# (debootstrap, then pip; cached in ~/.cache/lerobot_lfp/lerobot-0.6). Needs root: chroot and bind mounts.
# PYTEST_ARGS picks tests or their order (.ci/run starts with tests/test_study.py).
test-lerobot-0.6:
	.ci/lerobot-0.6.sh python -m pytest -q $(PYTEST_ARGS)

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
