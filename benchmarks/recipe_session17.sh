#!/bin/bash
# The seventeenth session's trials (results/recipe/README.md, "Seventeenth session"): the action head of gcbc and
# lmp, MSE (lmp's default, gcbc's before) against a mixture of 5 Gaussians over each chunk (gcbc's default since),
# on the study's play at 6,000 steps of 256 windows, training seeds 0-2, 8 validation cases a task. Two trials at a
# time, about 1.5 h on 2 cores. gcbc with MSE at seed 0 is the fifteenth session's `gcbc_ignore_light` (the same
# settings), lmp with MSE at seeds 0-2 are the fifteenth and sixteenth sessions' rows.
#
#   bash benchmarks/recipe_session17.sh <study work dir with data/play, e.g. outputs/reproduce/state14> \
#       [log, default outputs/recipe/trials_session17.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session17.jsonl}
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
PY=.venv/bin/python
mkdir -p "$(dirname "$LOG")"
GMM=(action_head=gmm relative_targets=reach continuous_loss_weight=1)
MSE=(action_head=mse relative_targets=standard continuous_loss_weight=25)  # lmp's defaults (and gcbc's before)
trial() {  # name, policy, seed, then --set fields
  local name=$1 policy=$2 seed=$3
  shift 3
  $PY benchmarks/recipe_trials.py --policy "$policy" --play-root "$WORK/data/play" --tasks all --cases 8 \
    --steps 6000 --batch-size 256 --seed "$seed" --eval-seed 0 --val-at 3000 --set "$@" --name "$name" --log "$LOG"
}
trial gcbc_gmm5_s0 gcbc 0 "${GMM[@]}" &
trial gcbc_default_s1 gcbc 1 "${MSE[@]}" &
wait
trial gcbc_gmm5_s1 gcbc 1 "${GMM[@]}" &
trial gcbc_default_s2 gcbc 2 "${MSE[@]}" &
wait
trial gcbc_gmm5_s2 gcbc 2 "${GMM[@]}" &
trial lmp_gmm5_s0 lmp 0 "${GMM[@]}" &
wait
trial lmp_gmm5_s1 lmp 1 "${GMM[@]}"
