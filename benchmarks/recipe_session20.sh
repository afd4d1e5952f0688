#!/bin/bash
# The twentieth session's trials (results/recipe/README.md, "Twentieth session"), on the study's play, 8 validation
# cases a task (144 episodes): lmp and gcbc with sign-free rotation features (`rotation_features=replace`: each
# quaternion's rotation-matrix columns appended, the quaternions zeroed) against today's default (the nineteenth
# session's `continuous_quaternions`, rows lmp_quat_s* / gcbc_quat_s* of results/recipe/trials_session19.jsonl, the
# same code path with rotation_features=none), seeds 0 and 1 at 6,000 steps, two trials side by side (about 20 min
# for the lmp pair, 8 for gcbc's); the policies are saved under outputs/recipe/session20/ for rotation_trace.py.
#
#   bash benchmarks/recipe_session20.sh <study work dir with data/play, the nineteenth session's rows used outputs/reproduce/state18> \
#       [log, default outputs/recipe/trials_session20.jsonl]
set -euo pipefail
WORK=${1:?the study work dir (its data/play is the trials play)}
LOG=${2:-outputs/recipe/trials_session20.jsonl}
SAVE=outputs/recipe/session20
source "$(dirname "$0")/recipe_trial.sh"
ROT=(--set rotation_features=replace)
trial lmp_rot_s0 lmp 0 6000 3000 "${ROT[@]}" &
trial lmp_rot_s1 lmp 1 6000 3000 "${ROT[@]}" &
wait
trial gcbc_rot_s0 gcbc 0 6000 3000 "${ROT[@]}" &
trial gcbc_rot_s1 gcbc 1 6000 3000 "${ROT[@]}" &
wait
