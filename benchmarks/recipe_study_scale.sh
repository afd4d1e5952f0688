#!/bin/bash
# Recipe checks at the study's scale (tenth session): gcbc trained 3,000 steps of 256 windows by `lerobot-lfp train` on
# the study's 180 minutes of play, under the play defaults and with one setting changed at a time, then scored on the
# three button tasks and on all 18 tasks (8 validation cases each). Results: results/recipe/README.md, tenth session.
#
#   bash benchmarks/recipe_study_scale.sh <study work dir, e.g. outputs/reproduce/state9> [out dir]
#
# The defaults' own checkpoints are the study's gcbc run (<work>/train/gcbc, 7,500 steps, saved every 1,500).
set -euo pipefail
WORK=${1:?the study work directory (holds data/play and train/gcbc)}
OUT=${2:-outputs/recipe_study_scale}
mkdir -p "$OUT"
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
PY=.venv/bin/python
score() {  # score <checkpoint> <label> <task|all>
  "$PY" -m lerobot_lfp.cli eval --policy.path="$1" --env.type=playground --env.task="$3" --env.cameras=[] \
    --env.split=val --eval.n_episodes=8 --eval.batch_size=8 --output_dir="$OUT/eval_$2_$3" 2>&1 |
    grep -E "% of|average over" | sed "s/^/$2 /" | tee -a "$OUT/scores.txt"
}
score_all() {  # score_all <checkpoint> <label>
  for task in push_red_button push_green_button push_blue_button all; do score "$1" "$2" "$task"; done
}
train() {  # train <label> <overrides...>
  local label=$1
  shift
  "$PY" -m lerobot_lfp.cli train --policy.type=gcbc --dataset.repo_id=local/lfp_play --dataset.root="$WORK/data/play" \
    --dataset.video_backend=pyav --output_dir="$OUT/$label" --job_name="$label" --steps=3000 --save_freq=1500 \
    --eval_freq=0 --log_freq=500 --batch_size=256 --num_workers=0 --seed=1000 --policy.device=cpu \
    --wandb.enable=false "$@" > "$OUT/$label.log" 2>&1
  for step in 001500 003000; do score_all "$OUT/$label/checkpoints/$step/pretrained_model" "$label-$step"; done
}
for step in 001500 003000; do score_all "$WORK/train/gcbc/checkpoints/$step/pretrained_model" "defaults-$step"; done
train short0 --policy.short_window_share=0
train nostd --policy.standardise_goal_difference=false
train uniform16 --policy.loss_step_position=uniform --policy.loss_steps=16
# The play defaults before the eighth session (benchmarks/recipe_all.sh's PRE8).
train pre8 --policy.state_embedding_dim=64 --policy.standardise_goal_difference=false --policy.optimizer_lr=2e-4 \
  --policy.relative_targets=reach --policy.continuous_loss_weight=25 --policy.short_window_share=0 \
  --policy.loss_steps=16 --policy.loss_step_position=uniform

# Execution noise in play (tenth session; results/recipe/trials_session10.jsonl): gcbc at the play defaults on 60 min of
# play collected with collect.ExecutionNoise, 3,000 steps of 256, all 18 tasks, 8 val cases; and the defaults'
# button curve on clean play.
T="$PY benchmarks/recipe_trials.py --policy gcbc --play-minutes 60 --tasks all --cases 8 --steps 3000 --batch-size 256 \
--seed 0 --data-seed 0 --eval-seed 0 --log $OUT/trials.jsonl"
$T --play-noise 0.02 --name s10-gcbc-noise0.02-s0
$T --play-noise 0.01 --name s10-gcbc-playnoise0.01-s0
$T --play-noise 0.02 --play-noise-moving 0.003 --name s10-gcbc-playnoise0.02playnoisemoving0.003-s0
$PY benchmarks/recipe_trials.py --policy gcbc --play-minutes 60 --tasks push_red_button,push_green_button,push_blue_button \
  --cases 8 --steps 9000 --batch-size 256 --seed 0 --data-seed 0 --eval-seed 0 --val-at 1500 3000 6000 \
  --name s10-gcbc-buttons-curve-s0 --log "$OUT/trials.jsonl"
