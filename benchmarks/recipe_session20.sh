#!/bin/bash
# The twentieth session's trial (results/recipe/README.md, "Twentieth session"), on the study's play, 8 validation
# cases a task (144 episodes): lmp with sign-free rotation features (`rotation_features=replace`: each quaternion's
# rotation-matrix columns appended, the quaternions zeroed) against today's default (the nineteenth session's
# `continuous_quaternions`, whose rows lmp_quat_s* in results/recipe/trials_session19.jsonl give 80.6 / 78.5% at
# the 3,000-step point of those 6,000-step runs, whose learning rate is constant; the same code path with
# rotation_features=none), seeds 0 and 1 at 3,000 steps, side by side, about 10 min; the policies are saved under
# outputs/recipe/session20/.
#
#   bash benchmarks/recipe_session20.sh <study work dir with data/play, the nineteenth session's rows used outputs/reproduce/state18> \
#       [log, default outputs/recipe/trials_session20.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session20.jsonl}
SAVE=outputs/recipe/session20
source "$(dirname "$0")/recipe_trial.sh"
ROT=(--set rotation_features=replace)
trial lmp_rot_s0 lmp 0 3000 3000 "${ROT[@]}" &
trial lmp_rot_s1 lmp 1 3000 3000 "${ROT[@]}" &
wait
