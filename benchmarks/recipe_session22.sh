#!/bin/bash
# The twenty-second session's trial (results/recipe/README.md, "Twenty-second session"), on the study's play, 8
# validation cases a task (144 episodes): does a decaying learning rate keep gcbc's early level to the end of a long
# run? The play recipe trains at a constant 1e-3; gcbc's validation wanders 59-69% over the study's 30,000 steps while
# lmp's climbs. `lr_schedule=cosine` (2% warm-up, then down to 1% of the rate at the run's last step) to 15,000 steps,
# validated at 6,000, 10,000 and 15,000, against today's defaults on the same seeds (seed 1's default row is the
# twenty-first session's gcbc_near_15k_s1, results/recipe/trials_session21.jsonl; the code path is the same).
# The policies are saved under outputs/recipe/session22/.
#
#   bash benchmarks/recipe_session22.sh <study work dir with data/play: outputs/reproduce/state18> \
#       [log, default outputs/recipe/trials_session22.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session22.jsonl}
SAVE=outputs/recipe/session22
source "$(dirname "$0")/recipe_trial.sh"
trial gcbc_cosine_15k_s0 gcbc 0 15000 "6000 10000" --set lr_schedule=cosine &
trial gcbc_cosine_15k_s1 gcbc 1 15000 "6000 10000" --set lr_schedule=cosine &
wait
# Second round: today's defaults to 15,000 steps on seeds 0 and 2 (the twenty-first session ran seed 1 only), cosine
# on seed 2; then lmp on 30 min of the same play (its first 10 episodes, the ablation's budget and 5,000 steps) with
# the cosine schedule, against the twenty-first session's lmp30_default_s* rows.
{ trial gcbc_default_15k_s0 gcbc 0 15000 "6000 10000"; trial gcbc_default_15k_s2 gcbc 2 15000 "6000 10000"; } &
{ trial gcbc_cosine_15k_s2 gcbc 2 15000 "6000 10000" --set lr_schedule=cosine
  trial lmp30_cosine_s0 lmp 0 5000 "2500" --play-episodes 10 --set lr_schedule=cosine; } &
wait
# Third round (beside the study's gcbc jobs, one lane): lmp on 30 min of play with the cosine schedule, the second
# seed. (A 10,000-step seed-0 run after it was cut off by a machine restart and not rerun.)
trial lmp30_cosine_s1 lmp 1 5000 "2500" --play-episodes 10 --set lr_schedule=cosine
