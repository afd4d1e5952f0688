# Shared preamble of the session trial scripts (benchmarks/recipe_session*.sh): source it after setting WORK (the
# study work dir whose data/play is the trials' play), LOG (the jsonl the rows go to) and SAVE (where trained
# policies are kept, empty for none).
#   trial NAME POLICY SEED STEPS VAL_AT [--set FIELD=VALUE ...]   (VAL_AT: a quoted list of steps, e.g. "3000")
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
mkdir -p "$(dirname "$LOG")"
trial() {
  local name=$1 policy=$2 seed=$3 steps=$4 val_at=$5
  shift 5
  local save=()
  if [ -n "${SAVE:-}" ]; then save=(--save "$SAVE/$name"); fi
  # shellcheck disable=SC2086  # val_at is a list of steps
  $PY benchmarks/recipe_trials.py --policy "$policy" --play-root "$WORK/data/play" --tasks all --cases 8 \
    --steps "$steps" --batch-size 256 --seed "$seed" --eval-seed 0 --val-at $val_at "$@" --name "$name" \
    --log "$LOG" "${save[@]}"
}
GMM=(action_head=gmm relative_targets=reach continuous_loss_weight=1)  # gcbc's mixture head (seventeenth session)
