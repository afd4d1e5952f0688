#!/usr/bin/env bash
# Evaluate one arm's checkpoint on validation scene goals and standard cases, in four niced one-thread processes:
# withdrawn-hand goals (two halves of the 15 tasks), compound goals, standard cases. Files land in OUT/.
#   bash results/scene_goals/evaluate_trial.sh CHECKPOINT OUT [WITHDRAWN_PER_TASK] [COMPOUND] [STANDARD_PER_TASK]
set -euo pipefail
CKPT=$1 OUT=$2 W=${3:-2} C=${4:-12} S=${5:-1}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 TORCH_NUM_THREADS=1 HF_HUB_OFFLINE=1 MUJOCO_GL=egl
PY=${PYTHON:-python}
HERE=$(dirname "$0")
mkdir -p "$OUT"
A=close_drawer,close_sliding,knock_object,open_drawer,open_sliding,pull_out_of_shelf,push_blue_button,push_green_button
B=push_red_button,put_in_shelf,rotate_left,rotate_right,sweep_left,sweep_object,sweep_right
nice -n 10 $PY "$HERE/evaluate_arm.py" "$CKPT" "$OUT/withdrawn_a.json" --withdrawn $W --compound 0 --standard 0 --tasks $A > "$OUT/withdrawn_a.log" 2>&1 &
nice -n 10 $PY "$HERE/evaluate_arm.py" "$CKPT" "$OUT/withdrawn_b.json" --withdrawn $W --compound 0 --standard 0 --tasks $B > "$OUT/withdrawn_b.log" 2>&1 &
nice -n 10 $PY "$HERE/evaluate_arm.py" "$CKPT" "$OUT/compound.json" --withdrawn 0 --compound $C --standard 0 > "$OUT/compound.log" 2>&1 &
nice -n 10 $PY "$HERE/evaluate_arm.py" "$CKPT" "$OUT/standard.json" --withdrawn 0 --compound 0 --standard $S > "$OUT/standard.log" 2>&1 &
wait
