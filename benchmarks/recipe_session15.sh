#!/bin/bash
# The fifteenth session's measurements (results/recipe/README.md, "Fifteenth session"): the button goal probe on the
# fourteenth session's lmp, then lmp and gcbc on the study's play at 6,000 steps with and without the desk's lights
# in the goal, 8 validation cases a task, and the standardisation floor. About 1.3 h on 2 cores (two trials at a time).
#
#   bash benchmarks/recipe_session15.sh <study work dir with data/play, e.g. outputs/reproduce/state14> \
#       [lmp checkpoint to probe, default <work>/train/lmp/checkpoints/030000/pretrained_model] \
#       [log, default outputs/recipe/trials_session15.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
CKPT=${2:-$WORK/train/lmp/checkpoints/030000/pretrained_model}
LOG=${3:-outputs/recipe/trials_session15.jsonl}
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
PY=.venv/bin/python
mkdir -p "$(dirname "$LOG")"
# Which part of a button goal sends the hand away (the fourteenth session's lmp presses 0 of 60 test buttons).
$PY benchmarks/button_goal_probe.py "$CKPT" --task push_red_button --cases 6
trial() {  # name, policy, then --set fields
  local name=$1 policy=$2
  shift 2
  $PY benchmarks/recipe_trials.py --policy "$policy" --play-root "$WORK/data/play" --tasks all --cases 8 \
    --steps 6000 --batch-size 256 --seed 0 --eval-seed 0 --val-at 3000 --set "$@" --name "$name" --log "$LOG"
}
trial ignore_light lmp 'goal_ignore=["light_"]' &
trial ignore_lightbutton lmp 'goal_ignore=["light_","button_"]' &
wait
trial baseline_defaults lmp 'goal_ignore=[]' &  # the defaults before this session
trial gcbc_ignore_light gcbc 'goal_ignore=["light_"]' &
wait
trial gcbc_baseline_defaults gcbc 'goal_ignore=[]'
# After the study: the goal - state standardisation's floor (default 0.05) with the lights hidden (the new default).
trial floor_0.2 lmp difference_scale_floor=0.2 &
trial floor_0.5 lmp difference_scale_floor=0.5 &
wait
