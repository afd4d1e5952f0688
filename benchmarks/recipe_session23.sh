#!/bin/bash
# The twenty-third session's trial (results/recipe/README.md, "Twenty-third session"), on the study's play, 8
# validation cases a task (144 episodes): lmp on 30 minutes of play (the ablation's budget, the play's first 10
# episodes, 5,000 steps, validated at 2,500 and 5,000) is 15 points behind BC, and trained longer it gets worse
# (sixteenth session: 63.9% at 5,000, 55.6 / 62.0% at 10,000 / 15,000), the signature of too little data for the
# network. Observation noise as augmentation: N(0, 0.1) on the normalised state while training (calvin_agent uses
# 0.01; 0.01 tied for gcbc on 60 min of play in the seventh session, 0.01-0.03 lost on a plain MLP's 100 demos), against
# today's defaults on the same seeds, rerun beside it (the play is collected afresh this session).
# Ran: the first round, stopped after its 2,500-step validation (37.5 / 33.3% against the defaults' 60.4 / 72.2% of
# the twenty-first session); the second round was not run. The policies are saved under outputs/recipe/session23/.
#
#   bash benchmarks/recipe_session23.sh <study work dir with data/play: outputs/reproduce/state23> \
#       [log, default outputs/recipe/trials_session23.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session23.jsonl}
SAVE=outputs/recipe/session23
source "$(dirname "$0")/recipe_trial.sh"
trial lmp30_noise10_s0 lmp 0 5000 "2500" --play-episodes 10 --set state_noise_std=0.1 &
trial lmp30_noise10_s1 lmp 1 5000 "2500" --play-episodes 10 --set state_noise_std=0.1 &
wait
trial lmp30_default_s0 lmp 0 5000 "2500" --play-episodes 10 &
trial lmp30_default_s1 lmp 1 5000 "2500" --play-episodes 10 &
wait
