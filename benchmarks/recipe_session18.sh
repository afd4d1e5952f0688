#!/bin/bash
# The eighteenth session's trials (results/recipe/README.md, "Eighteenth session"): lmp with the hand's orientation
# hidden from the goal (the goal's gripper quaternion and arm joints zeroed, beside the lights the default already
# hides), against today's defaults, on the study's play at 6,000 steps of 256 windows, 8 validation cases a task.
# The rotation traces (rotation_trace.py) show the hand closing pre-turned towards the goal's yaw; this asks whether
# the goal's hand orientation is what pulls it. Each trained policy is saved under outputs/recipe/session18/<name>
# (for rotation_trace.py). Two trials at a time, about 20 min each pair on 2 cores, and gcbc at 15,000 steps
# (15 min a seed): 1.7 h.
#
#   bash benchmarks/recipe_session18.sh <study work dir with data/play, e.g. outputs/reproduce/state18> \
#       [log, default outputs/recipe/trials_session18.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session18.jsonl}
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
PY=.venv/bin/python
mkdir -p "$(dirname "$LOG")"
trial() {  # name, policy, seed, then --set fields
  local name=$1 policy=$2 seed=$3
  shift 3
  $PY benchmarks/recipe_trials.py --policy "$policy" --play-root "$WORK/data/play" --tasks all --cases 8 \
    --steps 6000 --batch-size 256 --seed "$seed" --eval-seed 0 --val-at 3000 "$@" --name "$name" --log "$LOG" \
    --save "outputs/recipe/session18/$name"
}
HIDE_ORIENTATION=(--set 'goal_ignore=["light_","ee_q","joint"]')  # the hand's quaternion and the 7 arm joints
HIDE_YAW=(--set 'goal_ignore=["light_","ee_qx","ee_qy","joint7"]')  # only what carries the top-down hand's yaw
trial lmp_default_s0 lmp 0 &
trial lmp_hide_hand_orientation_s0 lmp 0 "${HIDE_ORIENTATION[@]}" &
wait
trial lmp_hide_hand_yaw_s0 lmp 0 "${HIDE_YAW[@]}" &
trial lmp_default_s1 lmp 1 &
wait
trial lmp_hide_hand_yaw_s1 lmp 1 "${HIDE_YAW[@]}" &
trial lmp_hide_hand_orientation_s1 lmp 1 "${HIDE_ORIENTATION[@]}" &
wait
# gcbc's action head at 15,000 steps (the seventeenth session's mixture won at 6,000 on three seeds and lost at the
# study's 30,000 on its one run): seeds 0 and 1, validated at 6,000, 10,000 and 15,000.
GMM=(action_head=gmm relative_targets=reach continuous_loss_weight=1)
gcbc15k() {  # name, seed, then --set fields
  local name=$1 seed=$2
  shift 2
  $PY benchmarks/recipe_trials.py --policy gcbc --play-root "$WORK/data/play" --tasks all --cases 8 \
    --steps 15000 --batch-size 256 --seed "$seed" --eval-seed 0 --val-at 6000 10000 "$@" --name "$name" --log "$LOG"
}
for seed in 0 1; do
  gcbc15k "gcbc_mse_15k_s$seed" "$seed" &
  gcbc15k "gcbc_gmm5_15k_s$seed" "$seed" --set "${GMM[@]}" &
  wait
done
