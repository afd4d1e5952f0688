#!/bin/bash
# The twenty-fifth session's run-time trial (results/recipe/README.md, "Twenty-fifth session"): how many actions of
# each 16-action chunk the study's lmp executes before it predicts a new one (`n_action_steps`, 16 = the whole chunk,
# the default), at run time only, on the study's chosen checkpoint: 8 validation cases a task (144 episodes) and 100
# validation chains, each setting on the same seeded cases. Training is untouched.
#   bash benchmarks/run_time_session25.sh <checkpoint: outputs/reproduce/state25/train/lmp/checkpoints/030000/pretrained_model> \
#       [out dir, default outputs/recipe/session25_run_time] [n_action_steps values, default "16 8 4"]
set -euo pipefail
CK=$(realpath "$1"); OUT=$(realpath -m "${2:-outputs/recipe/session25_run_time}"); VALUES=${3:-16 8 4}
cd "$(dirname "$0")/.."
export HF_HUB_OFFLINE=1 MUJOCO_GL=egl OMP_NUM_THREADS=1
mkdir -p "$OUT"
for n in $VALUES; do
  .venv/bin/python -m lerobot_lfp.cli eval --policy.path="$CK" --policy.n_action_steps="$n" --env.type=playground \
    --env.task=all --env.cameras=[] --env.split=val --eval.n_episodes=8 --eval.batch_size=8 \
    --output_dir="$OUT/tasks_n$n" > "$OUT/tasks_n$n.log" 2>&1
  .venv/bin/python -m lerobot_lfp.cli eval --policy.path="$CK" --policy.n_action_steps="$n" --env.type=playground \
    --env.task=chain --env.cameras=[] --env.split=val --eval.batch_size=10 --chains=100 \
    --output_dir="$OUT/chains_n$n" > "$OUT/chains_n$n.log" 2>&1
  echo "n_action_steps=$n: tasks $(grep -io 'average[^%]*%' "$OUT/tasks_n$n.log" | tail -1);" \
       "chains $(grep -o 'average length [0-9.]* of 5 (95% CI [0-9.-]*' "$OUT/chains_n$n.log" | tail -1)"
done
