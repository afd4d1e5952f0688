#!/bin/bash
# The twenty-first session's trial (results/recipe/README.md, "Twenty-first session"), on the study's play, 8
# validation cases a task (144 episodes): near-goal windows. Scene-change windows start at least kappa_low = 17
# frames before their goal and the trained step sits at least min_goal_offset = 16 frames before it, so no trained
# (state, goal) pair is the last 16 frames of an approach with the change it ends in as the goal (the hand a few
# centimetres above a button). `kappa_low=2 min_goal_offset=1` lets windows end at the first scene
# change at least 2 frames ahead (the chunk's actions past the goal are masked out of the loss, as before). Against
# the nineteenth session's rows lmp_quat_s* / gcbc_quat_s* (results/recipe/trials_session19.jsonl: today's defaults,
# 6,000 steps, validated at 3,000 and 6,000; the code path is the same). The policies are saved under
# outputs/recipe/session21/.
#
#   bash benchmarks/recipe_session21.sh <study work dir with data/play, the nineteenth session's rows used outputs/reproduce/state18> \
#       [log, default outputs/recipe/trials_session21.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session21.jsonl}
SAVE=outputs/recipe/session21
source "$(dirname "$0")/recipe_trial.sh"
NEAR=(--set kappa_low=2 --set min_goal_offset=1)
LMP_WINDOWS=(--set kappa_low=17 --set min_goal_offset=16)  # lmp's (and gcbc's before this trial)
trial lmp_near_s0 lmp 0 6000 "3000 6000" "${NEAR[@]}" &
{ trial gcbc_near_s0 gcbc 0 6000 "3000 6000" "${NEAR[@]}"; trial gcbc_near_s1 gcbc 1 6000 "3000 6000" "${NEAR[@]}"; } &
wait
# Second round: lmp's second seed; gcbc's third seed, with today's defaults beside it (the nineteenth session has no
# gcbc seed-2 row with signed quaternions). gcbc's default windows are the near-goal ones since this trial, so its
# row "gcbc_default_s2" (the windows it had when it ran) pins the former ones.
trial lmp_near_s1 lmp 1 6000 "3000 6000" "${NEAR[@]}" &
{ trial gcbc_near_s2 gcbc 2 6000 "3000 6000" "${NEAR[@]}"; trial gcbc_default_s2 gcbc 2 6000 "3000 6000" "${LMP_WINDOWS[@]}"; } &
wait
# Third round (beside the study's gcbc jobs, one lane): lmp on 30 min of the same play (its first 10 episodes, the
# ablation's budget), 5,000 steps as the ablation trains it, today's windows against near-goal ones.
trial lmp30_default_s0 lmp 0 5000 "2500 5000" --play-episodes 10
trial lmp30_near_s0 lmp 0 5000 "2500 5000" --play-episodes 10 "${NEAR[@]}"
trial lmp30_default_s1 lmp 1 5000 "2500 5000" --play-episodes 10
trial lmp30_near_s1 lmp 1 5000 "2500 5000" --play-episodes 10 "${NEAR[@]}"
# Fourth round: does gcbc's 6,000-step gain hold to 15,000 steps? Seed 1 (the largest gain at 6,000), validated at
# 6,000, 10,000 and 15,000, the near-goal windows (now gcbc's default) against the former ones.
trial gcbc_near_15k_s1 gcbc 1 15000 "6000 10000" "${NEAR[@]}"
trial gcbc_lmpwindows_15k_s1 gcbc 1 15000 "6000 10000" "${LMP_WINDOWS[@]}"
