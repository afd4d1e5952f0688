#!/bin/bash
# The eleventh session's recipe trials (results/recipe/README.md, "Eleventh session"): gcbc / lmp at the play defaults
# on simulated play (seed 0; 60 or 180 min, the study's amount), on the expert demos as unlabelled episodes, or on a
# study's own play (--play-root), 3,000-30,000 steps of 256 windows, 8 validation cases of each task. Two at a time.
#
#   bash benchmarks/recipe_session11.sh [log, default outputs/recipe/trials_session11.jsonl]
set -euo pipefail
LOG=${1:-outputs/recipe/trials_session11.jsonl}
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
B=push_red_button,push_green_button,push_blue_button
T=".venv/bin/python benchmarks/recipe_trials.py --tasks all --cases 8 --batch-size 256 --data-seed 0 --eval-seed 0 --log $LOG"
run() { "$@" > /dev/null & if (( $(jobs -r | wc -l) >= 2 )); then wait -n; fi; }
# Execution noise faded near the block and the handles (collect.ExecutionNoise's `clear`), 60 min of play.
run $T --policy gcbc --play-minutes 60 --steps 3000 --seed 0 --play-noise 0.02 --play-noise-clear 0.05 --name s11-gcbc-noise0.02-clear-s0
for s in 0 1 2; do
  run $T --policy gcbc --play-minutes 60 --steps 3000 --seed $s --play-noise 0.02 --play-noise-clear 0.05 \
    --play-noise-moving 0.003 --name s11-gcbc-noise0.02-clearmoving-s$s
done
# The goal conditioning without play: the 18 tasks' expert demos as unlabelled episodes (and the buttons' alone).
run $T --policy gcbc --play-from-demos --steps 3000 --seed 0 --name s11-gcbc-fromdemos-s0
run $T --policy gcbc --play-from-demos --steps 3000 --seed 0 --set 'goal_ignore=["ee_","gripper_width","joint"]' \
  --name s11-gcbc-fromdemos-nohandgoal-s0
run $T --policy gcbc --play-from-demos --steps 3000 --seed 0 --set 'goal_ignore=["button_"]' --name s11-gcbc-fromdemos-nobuttongoal-s0
run $T --policy gcbc --play-from-demos --demo-tasks $B --tasks $B --steps 3000 --seed 0 --name s11-gcbc-buttondemos-base-s0
run $T --policy gcbc --play-from-demos --demo-tasks $B --tasks $B --steps 3000 --seed 0 --set short_window_share=0 \
  --name s11-gcbc-buttondemos-noshort-s0
# The hand hidden from the goal, 60 min of play.
run $T --policy gcbc --play-minutes 60 --steps 3000 --seed 0 --set 'goal_ignore=["ee_","gripper_width","joint"]' \
  --name s11-gcbc-nohandgoal-s0
# 180 min of play: the defaults over three training seeds, the goal-difference floor, longer training.
run $T --policy gcbc --play-minutes 180 --steps 3000 --seed 0 --name s11-gcbc-play180-s0
for s in 1 2; do run $T --policy gcbc --play-minutes 180 --steps 3000 --seed $s --name s11-gcbc-play180-default-s$s; done
for f in 0.5 1.0; do
  run $T --policy gcbc --play-minutes 180 --steps 3000 --seed 0 --set difference_scale_floor=$f --name s11-gcbc-play180-floor$f-s0
done
for s in 1 2; do
  run $T --policy gcbc --play-minutes 180 --steps 3000 --seed $s --set difference_scale_floor=0.5 --name s11-gcbc-play180-floor0.5-s$s
done
run $T --policy gcbc --play-minutes 180 --steps 30000 --seed 0 --val-at 6000 12000 20000 --name s11-gcbc-play180-30k-s0
run $T --policy gcbc --play-minutes 180 --steps 20000 --seed 0 --val-at 3000 6000 12000 --ema 0.999 --name s11-gcbc-play180-ema0.999-s0
run $T --policy lmp --play-minutes 180 --steps 30000 --seed 0 --val-at 6000 12000 20000 \
  --save outputs/recipe/ckpt_lmp_play180_30k --name s11-lmp-play180-30k-s0
run $T --policy lmp --play-minutes 180 --steps 6000 --seed 1 --val-at 3000 --name s11-lmp-play180-6k-s1
# The study's own play (the ninth session's run): is the study's gap in its data or in lerobot-lfp train?
run $T --policy lmp --play-root outputs/reproduce/state9/data/play --steps 6000 --seed 0 --val-at 3000 --name s11-lmp-studyplay-6k-s0
run $T --policy gcbc --play-root outputs/reproduce/state9/data/play --steps 6000 --seed 0 --val-at 3000 --name s11-gcbc-studyplay-6k-s0
wait
# The 30,000-step lmp on 8 more validation cases of each task (cases 8-15).
.venv/bin/lerobot-lfp eval --policy.path=outputs/recipe/ckpt_lmp_play180_30k --env.type=playground --env.task=all \
  --env.cameras=[] --env.split=val --eval.n_episodes=8 --eval.batch_size=8 --seed=8 \
  --output_dir=outputs/recipe/eval_lmp30k_val8to15
.venv/bin/lerobot-lfp eval --policy.path=outputs/recipe/ckpt_lmp_play180_30k --env.type=playground --env.task=all \
  --env.cameras=[] --env.split=val --env.perturbation=0.4 --eval.n_episodes=8 --eval.batch_size=8 \
  --output_dir=outputs/recipe/eval_lmp30k_val_perturbed0.4
