#!/usr/bin/env bash
# Train one arm of the scene-goal trial: lmp on the play at WORK/data/play (state only), the study's play recipe with
# its batch of 256, for STEPS steps (checkpoints at half and all), seed 1000, one thread, niced.
#   bash results/scene_goals/train_arm.sh WORK ARM [STEPS]     ARM: current | scene | scene_noswap | gcbc_current | gcbc_scene
set -euo pipefail
WORK=$1 ARM=$2 STEPS=${3:-5000}
SCENE=(--policy.goal_delay_frames=90 --policy.goal_delay_share=0.5 --policy.goal_hand_swap_share=0.25
       --policy.goal_lights=change)
case $ARM in
  current) TYPE=lmp EXTRA=() ;;
  scene) TYPE=lmp EXTRA=("${SCENE[@]}") ;;
  scene_noswap) TYPE=lmp EXTRA=("${SCENE[@]:0:2}" --policy.goal_lights=change) ;;
  gcbc_current) TYPE=gcbc EXTRA=() ;;
  gcbc_scene) TYPE=gcbc EXTRA=("${SCENE[@]}") ;;
  *) echo "unknown arm $ARM" >&2; exit 2 ;;
esac
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 TORCH_NUM_THREADS=1 HF_HUB_OFFLINE=1 MUJOCO_GL=egl
exec nice -n 10 "${PYTHON:-python}" -m lerobot_lfp.cli train --policy.type=$TYPE --dataset.repo_id=local/lfp_play \
  --dataset.root="$WORK/data/play" --dataset.video_backend=pyav --output_dir="$WORK/train/$ARM" --job_name=$ARM \
  --steps=$STEPS --save_freq=$((STEPS / 2)) --eval_freq=0 --log_freq=100 --batch_size=256 --num_workers=0 \
  --seed=1000 --policy.device=cpu --wandb.enable=false --lfp.val_freq=1000 "${EXTRA[@]}"
