#!/bin/bash
# The twenty-fourth session's trial (results/recipe/README.md, "Twenty-fourth session"), on the study's play (the
# twenty-fourth session's whole run, outputs/reproduce/state24), 8 validation cases a task (144 episodes): lmp with
# the decaying learning rate gcbc adopted in the twenty-second session (`lr_schedule=cosine`: 2% warm-up, then down to
# 1% of the rate at the run's last step) against today's constant rate, 15,000 steps of 256 windows, validated at
# 6,000 / 10,000 / 15,000. Rounds pair the two on one seed, so a stopped run still leaves a fair comparison.
# Ran: the first round (seed 0) as here; the second (seed 1) validated at 15,000 only, for want of session time
# (results/recipe/session24/round2.sh).
#
#   bash benchmarks/recipe_session24.sh <study work dir with data/play: outputs/reproduce/state24> \
#       [log, default outputs/recipe/trials_session24.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session24.jsonl}
SAVE=
source "$(dirname "$0")/recipe_trial.sh"
for seed in 0 1; do
  trial "lmp_cosine_15k_s$seed" lmp "$seed" 15000 "6000 10000 15000" --set lr_schedule=cosine &
  trial "lmp_constant_15k_s$seed" lmp "$seed" 15000 "6000 10000 15000" &
  wait
done
