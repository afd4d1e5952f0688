#!/bin/bash
# The twenty-fifth session's trial (results/recipe/README.md, "Twenty-fifth session"), on the study's play (the
# twenty-fourth session's run, outputs/reproduce/state24; the twenty-fifth's lmp rerun shares it), 8 validation cases
# a task (144 episodes): lmp on 30 minutes of play (the ablation's budget, the play's first 10 episodes, 5,000 steps,
# validated at 2,500 and 5,000) is 18 points behind BC (59.4 against 77.8% in the twenty-fourth session's study), and
# at a constant rate it got worse when trained longer (sixteenth session): too little data for the network. Two
# regularisers against today's defaults (now with the decaying rate): observation noise at calvin_agent's level,
# N(0, 0.01) on the normalised state (0.1 lost by 23-39 points in the twenty-third session), and a smaller policy
# network (two layers of 256 units instead of 512); then weight decay (1e-4, Adam's L2 term). Rounds of two side by
# side; seed 0 first, so a stopped run still leaves each candidate against the defaults on one seed. Ran: rounds 1-3,
# then round 4 alone (ROUNDS=4).
#
#   [ROUNDS="1 2 3 4"] bash benchmarks/recipe_session25.sh <study work dir with data/play: outputs/reproduce/state24> \
#       [log, default outputs/recipe/trials_session25.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session25.jsonl}
SAVE=
source "$(dirname "$0")/recipe_trial.sh"
round1() {
  trial lmp30_default_s0 lmp 0 5000 "2500 5000" --play-episodes 10 &
  trial lmp30_noise01_s0 lmp 0 5000 "2500 5000" --play-episodes 10 --set state_noise_std=0.01 &
  wait
}
round2() {
  trial lmp30_mlp256_s0 lmp 0 5000 "2500 5000" --play-episodes 10 --set "policy_mlp_dims=[256,256]" &
  trial lmp30_default_s1 lmp 1 5000 "2500 5000" --play-episodes 10 &
  wait
}
round3() {
  trial lmp30_noise01_s1 lmp 1 5000 "2500 5000" --play-episodes 10 --set state_noise_std=0.01 &
  trial lmp30_mlp256_s1 lmp 1 5000 "2500 5000" --play-episodes 10 --set "policy_mlp_dims=[256,256]" &
  wait
}
round4() {  # weight decay (Adam's L2 term), both seeds; against rounds 1-2's defaults
  trial lmp30_wd1e-4_s0 lmp 0 5000 "2500 5000" --play-episodes 10 --set optimizer_weight_decay=0.0001 &
  trial lmp30_wd1e-4_s1 lmp 1 5000 "2500 5000" --play-episodes 10 --set optimizer_weight_decay=0.0001 &
  wait
}
for r in ${ROUNDS:-1 2 3 4}; do "round$r"; done
