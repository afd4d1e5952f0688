#!/bin/bash
# The twelfth session's measurements (results/recipe/README.md, "Twelfth session"): the study's lmp and gcbc at
# 30,000 steps through the study's own jobs (training, evaluation with its validation choice, test and perturbed
# cases, chains), the button trace of that lmp, the play event counts of play seeds 0 and 1000, and lmp's beta on the
# study's play. About 3 h on 2 cores.
#
#   bash benchmarks/recipe_session12.sh [work dir, default outputs/reproduce/state12] [log, default outputs/recipe/trials_session12.jsonl]
set -euo pipefail
WORK=${1:-outputs/reproduce/state12}
LOG=${2:-outputs/recipe/trials_session12.jsonl}
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
# lmp's and gcbc's study jobs and what they need (the play's collection), with the code they ran on: commit 7ba5586
# (lmp's beta then 0.05; today's default is 0.5), from a worktree so its package is the one imported (python -m from
# that directory). The same as `reproduce --preset state --only chains_lmp chains_gcbc`, which 7ba5586 predates.
# Outputs in $WORK/eval/*.json.
WORK=$(realpath -m "$WORK")
PY=$(realpath .venv/bin/python)
TREE=$(mktemp -d)/lfp-7ba5586
git worktree add --detach "$TREE" 7ba5586
(cd "$TREE" && "$PY" - "$WORK" <<'PYEOF'
import sys
from pathlib import Path

from lerobot_lfp.study.jobs import run_jobs
from lerobot_lfp.study.pipeline import Study
from lerobot_lfp.study.presets import get_preset

work = Path(sys.argv[1])
names = {"collect_play", "train_lmp", "train_gcbc", "eval_lmp", "eval_gcbc", "chains_lmp", "chains_gcbc"}
jobs = [j for j in Study(get_preset("state"), work, work / "report").jobs() if j.name in names]
run_jobs(jobs, work, 2, {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "TQDM_DISABLE": "1", "PYTHONUNBUFFERED": "1"})
PYEOF
)
git worktree remove --force "$TREE"
LMP=$WORK/train/lmp/checkpoints/030000/pretrained_model
for t in push_red_button push_green_button; do
  .venv/bin/python benchmarks/button_trace.py "$LMP" --task $t --cases 6 --split val
done
for seed in 0 1000; do  # oracle events over 180 min of play (lerobot_lfp.envs.play_agent.play_event_counts)
  .venv/bin/python -c "import json; from lerobot_lfp.envs.play_agent import play_event_counts as c; \
e, b = c(180, seed=$seed); print(json.dumps({'seed': $seed, 'events': dict(sorted(e.items())), 'behaviours': dict(sorted(b.items()))}))"
done
T=".venv/bin/python benchmarks/recipe_trials.py --policy lmp --play-root $WORK/data/play --tasks all --cases 8 \
  --steps 6000 --batch-size 256 --seed 0 --eval-seed 0 --val-at 3000 --log $LOG"
$T --set beta=0.2 --name lmp-studyplay-beta0.2 > /dev/null &
$T --set beta=0.5 --name lmp-studyplay-beta0.5 > /dev/null &
wait
S1=".venv/bin/python benchmarks/recipe_trials.py --policy lmp --play-root $WORK/data/play --tasks all --cases 8 \
  --steps 3000 --batch-size 256 --seed 1 --eval-seed 0 --log $LOG"
$S1 --set beta=0.05 --name lmp-studyplay-beta0.05-s1 > /dev/null &
$S1 --set beta=0.5 --name lmp-studyplay-beta0.5-s1 > /dev/null &
wait
