#!/bin/bash
# The twenty-fourth session's seed-1 round as it ran (benchmarks/recipe_session24.sh's second round, validated at
# 15,000 steps only for want of session time). From the repo root:
#   bash results/recipe/session24/round2.sh [study work dir, default outputs/reproduce/state24]
set -euo pipefail
cd "$(dirname "$0")/../../.."
WORK=${1:-outputs/reproduce/state24}; LOG=outputs/recipe/trials_session24.jsonl; SAVE=
source benchmarks/recipe_trial.sh
trial lmp_cosine_15k_s1 lmp 1 15000 "15000" --set lr_schedule=cosine &
trial lmp_constant_15k_s1 lmp 1 15000 "15000" &
wait
