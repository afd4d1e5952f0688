#!/bin/bash
# The nineteenth session's trials (results/recipe/README.md, "Nineteenth session"), on the study's play, 8 validation
# cases a task (144 episodes). First gcbc's mixture head against MSE at 15,000 steps on a third training seed (seeds
# 0 and 1: the eighteenth session), about 13 min on 2 cores. Then lmp with each quaternion of a window and of the goal
# signed like the current state's (`continuous_quaternions=true`) against the same off, seeds 0 and 1 at 6,000
# steps, two trials side by side (about 20 min a pair), and gcbc likewise; the policies are saved under
# outputs/recipe/session19/ (for rotation_trace.py and the validation chains).
#
#   bash benchmarks/recipe_session19.sh <study work dir with data/play, e.g. outputs/reproduce/state18> \
#       [log, default outputs/recipe/trials_session19.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session19.jsonl}
SAVE=outputs/recipe/session19
source "$(dirname "$0")/recipe_trial.sh"
# (Run before continuous_quaternions became the play recipe's default: off here, as then.)
trial gcbc_mse_15k_s2 gcbc 2 15000 "6000 10000" --set continuous_quaternions=false &
trial gcbc_gmm5_15k_s2 gcbc 2 15000 "6000 10000" --set "${GMM[@]}" continuous_quaternions=false &
wait
# The quaternions signed like the current state's (continuous_quaternions, the play recipe's default since this
# session's trials) against the same off (the default when the first two pairs ran, so their rows name no --set).
QUAT=(--set continuous_quaternions=true)
NO_QUAT=(--set continuous_quaternions=false)
for seed in 0 1; do
  trial "lmp_default_s$seed" lmp "$seed" 6000 3000 "${NO_QUAT[@]}" &
  trial "lmp_quat_s$seed" lmp "$seed" 6000 3000 "${QUAT[@]}" &
  wait
done
# gcbc, the same two settings, seeds 0 and 1 at 6,000 steps (about 8 min a pair).
for seed in 0 1; do
  trial "gcbc_default_s$seed" gcbc "$seed" 6000 3000 "${NO_QUAT[@]}" &
  trial "gcbc_quat_s$seed" gcbc "$seed" 6000 3000 "${QUAT[@]}" &
  wait
done
# The four lmp policies on 100 validation chains (issue 12), two at a time (about 10 min each).
chains() {  # trial name
  HF_HUB_OFFLINE=1 MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/lerobot-lfp eval --policy.path="$SAVE/$1" \
    --env.type=playground --env.cameras=[] --env.split=val --eval.batch_size=10 --chains=100 \
    --output_dir="$SAVE/chains_val/$1" > "$SAVE/chains_val_$1.log" 2>&1
  echo "$1: $(grep -o 'average length [0-9.]* of 5 (95% CI [0-9.-]*' "$SAVE/chains_val_$1.log" | tail -1)"
}
for seed in 0 1; do
  chains "lmp_default_s$seed" &
  chains "lmp_quat_s$seed" &
  wait
done
