#!/bin/bash
# The twenty-seventh session's run-time trial (results/recipe/README.md, "Twenty-seventh session"): lmp's run-time
# sampling, training untouched. One variant (a name and its `--policy.*` overrides, none = today's defaults) on each
# given checkpoint: 100 validation chains and 8 validation cases a task (144 episodes), the same seeded cases for
# every variant, so each pair compares chain by chain (benchmarks/chains_paired.py). STREAMS=K runs the chains on K
# random streams of the policy's draws (`--chain_streams`, default 1).
#   bash benchmarks/run_time_session27.sh <out dir> <variant name> "<overrides>" <checkpoint> [<checkpoint> ...]
# e.g. bash benchmarks/run_time_session27.sh outputs/recipe/session27 temp05 "--policy.sampling_temperature=0.5" \
#        outputs/reproduce/state26/train/lmp/checkpoints/0{20,25,30}000/pretrained_model
set -euo pipefail
OUT=$(realpath -m "$1"); NAME=$2; OVERRIDES=$3; shift 3
cd "$(dirname "$0")/.."
export HF_HUB_OFFLINE=1 MUJOCO_GL=egl OMP_NUM_THREADS=1
mkdir -p "$OUT"
for CK in "$@"; do
  CK=$(realpath "$CK"); i=$(basename "$(dirname "$CK")")  # the step: checkpoints/<step>/pretrained_model
  # shellcheck disable=SC2086  # the overrides are separate words
  .venv/bin/python -m lerobot_lfp.cli eval --policy.path="$CK" $OVERRIDES --env.type=playground --env.task=chain \
    --env.cameras=[] --env.split=val --eval.batch_size=10 --chains="${CHAINS:-100}" --chain_streams="${STREAMS:-1}" \
    --output_dir="$OUT/ck${i}_chains_$NAME" > "$OUT/ck${i}_chains_$NAME.log" 2>&1
  # shellcheck disable=SC2086
  .venv/bin/python -m lerobot_lfp.cli eval --policy.path="$CK" $OVERRIDES --env.type=playground --env.task=all \
    --env.cameras=[] --env.split=val --eval.n_episodes="${TASK_EPISODES:-8}" --eval.batch_size="${TASK_EPISODES:-8}" \
    --output_dir="$OUT/ck${i}_tasks_$NAME" > "$OUT/ck${i}_tasks_$NAME.log" 2>&1
  echo "checkpoint $i, $NAME ($OVERRIDES):" \
       "chains $(grep -o 'average length [0-9.]* of 5 (95% CI [0-9.-]*' "$OUT/ck${i}_chains_$NAME.log" | tail -1);" \
       "tasks $(grep -iso 'average[^%]*%' "$OUT/ck${i}_tasks_$NAME.log" | tail -1)" | tee -a "$OUT/summary.txt"
done
