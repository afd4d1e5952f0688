#!/bin/bash
# The twenty-sixth session's run-time trial (results/recipe/README.md, "Twenty-sixth session"): when lmp re-draws its
# plan after a chain's goal change. Before: on the episode's clock (every 16th step of the episode), so after a goal
# change mid-chunk the plan was re-drawn mid-chunk and each later chunk was decoded under a plan drawn up to 15 steps
# before its own start. Now: each env counts from its last draw, so plan and chunk restart together (as in training,
# where the plan describes the window that starts at the chunk's first step). Single-task episodes have no goal change;
# they differ only in the random draws once an env of a batch has finished its episode and been reset (TASK_EPISODES
# cases a task, default 0 = not run). Run on the same checkpoints and seeded validation chains:
#   bash benchmarks/plan_clock_session26.sh <worktree of the old code, e.g. git worktree add /tmp/old bc20580> \
#       <out dir> <checkpoint> [<checkpoint> ...]   (CHAINS=100 validation chains)
set -euo pipefail
OLD=$(realpath "$1"); OUT=$(realpath -m "$2"); shift 2
cd "$(dirname "$0")/.."
NEW=$(pwd); PY="$NEW/.venv/bin/python"
export HF_HUB_OFFLINE=1 MUJOCO_GL=egl OMP_NUM_THREADS=1
mkdir -p "$OUT"

STEPS=()
for CK in "$@"; do
  CK=$(realpath "$CK"); i=$(basename "$(dirname "$CK")")  # the step: checkpoints/<step>/pretrained_model
  STEPS+=("$i")
  echo "checkpoint $i: $CK" | tee -a "$OUT/checkpoints.txt"
  for code in old new; do
    src=$([ "$code" = old ] && echo "$OLD" || echo "$NEW")
    # python -m puts the working directory first on sys.path: run each code from its own tree.
    (cd "$src" && PYTHONPATH="$src" "$PY" -m lerobot_lfp.cli eval --policy.path="$CK" --env.type=playground \
      --env.task=chain --env.cameras=[] --env.split=val --eval.batch_size=10 --chains="${CHAINS:-100}" \
      --output_dir="$OUT/ck${i}_chains_$code" > "$OUT/ck${i}_chains_$code.log" 2>&1)
    [ "${TASK_EPISODES:-0}" -gt 0 ] && (cd "$src" && PYTHONPATH="$src" "$PY" -m lerobot_lfp.cli eval --policy.path="$CK" --env.type=playground \
      --env.task=all --env.cameras=[] --env.split=val --eval.n_episodes="$TASK_EPISODES" --eval.batch_size="$TASK_EPISODES" \
      --output_dir="$OUT/ck${i}_tasks_$code" > "$OUT/ck${i}_tasks_$code.log" 2>&1)
    echo "checkpoint $i, $code code ($(cd "$src" && "$PY" -c 'import lerobot_lfp; print(lerobot_lfp.__file__)')): chains" \
         "$(grep -o 'average length [0-9.]* of 5 (95% CI [0-9.-]*' "$OUT/ck${i}_chains_$code.log" | tail -1);" \
         "tasks $(grep -iso 'average[^%]*%' "$OUT/ck${i}_tasks_$code.log" | tail -1)" | tee -a "$OUT/summary.txt"
  done
done
# Chain by chain: the later subtasks (2-5) done of those reached are where the change can show.
"$PY" benchmarks/chains_paired.py "$OUT/ckSTEP_chains_old" "$OUT/ckSTEP_chains_new" --steps "${STEPS[@]}" \
  | tee "$OUT/paired.md"
