#!/bin/bash
# The pixel recipe's validation trial (results/pixels/README.md): 30 min of play with the static camera at 64 px, a
# frozen encoder trained on it (goal-conditioned action prediction) against the same encoder left at its random
# initialisation and against no image at all (embeddings divided by 1e9: proprioception only), gcbc on each,
# 2 validation cases per task. Usage: bash results/pixels/run_trial.sh WORK   (from the repo root, .venv installed)
set -euo pipefail
WORK=${1:?usage: run_trial.sh WORK}
export HF_HUB_OFFLINE=1 MUJOCO_GL=egl OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
BIN=.venv/bin
mkdir -p "$WORK"
[[ -f $WORK/play/meta/info.json ]] || $BIN/lerobot-lfp collect play --minutes 30 --episode-minutes 3 --seed 1000 \
  --root "$WORK/play" --image-size 64 --workers 1 --no-progress
enc() {  # NAME STEPS
  [[ -f $WORK/enc_$1/encoder_config.json ]] || $BIN/python -m lerobot_lfp.vision.train_encoder --root "$WORK/play" \
    --out "$WORK/enc_$1" --cameras static --objective action --steps "$2" --batch 64 --holdout 0.1
}
enc action 1200
enc random 0
[[ -f $WORK/enc_blind/encoder_config.json ]] || $BIN/python -c "
import sys, torch
from lerobot_lfp.vision.encoder import load_encoder, save_encoder
e = load_encoder(sys.argv[1])
with torch.no_grad():
    e.std.fill_(1e9)
save_encoder(e, sys.argv[2], extra={'note': 'embeddings divided by 1e9: a proprioception-only reference'})
" "$WORK/enc_random" "$WORK/enc_blind"
for e in action random; do $BIN/python -m lerobot_lfp.vision.probe --encoder "$WORK/enc_$e" --root "$WORK/play" \
  > "$WORK/probe_$e.json"; done
arm() {  # NAME TYPE ENCODER STEPS
  $BIN/lerobot-lfp train --policy.type=$2 --policy.device=cpu --policy.push_to_hub=false \
    --policy.vision_encoder_path="$WORK/enc_$3" --policy.window_sampling=uniform --policy.short_window_share=0 \
    --dataset.repo_id=local/play_pixels --dataset.root="$WORK/play" --dataset.video_backend=pyav \
    --steps=$4 --batch_size=256 --eval_freq=0 --save_freq=$4 --log_freq=500 --seed=1000 \
    --output_dir="$WORK/$1" --env.type=playground --env.cameras='[static]' --env.image_size=64 \
    --wandb.enable=false --num_workers=0 > "$WORK/$1.train.log" 2>&1
  $BIN/lerobot-lfp eval --policy.path="$WORK/$1/checkpoints/last/pretrained_model" --env.type=playground \
    --env.task=all --env.split=val --env.cameras='[static]' --env.image_size=64 --env.episode_length=300 \
    --eval.n_episodes=2 --eval.batch_size=2 --output_dir="$WORK/$1/eval_val" > "$WORK/$1.eval.log" 2>&1
  cp "$WORK/$1/eval_val/eval_tasks.md" "results/pixels/val_trial/$1.md"
}
arm gcbc_action gcbc action 6000
arm gcbc_random gcbc random 6000
arm gcbc_blind gcbc blind 6000
