set -euo pipefail
cd /work/main
WORK=outputs/reproduce/state24; LOG=outputs/recipe/trials_session24.jsonl; SAVE=
source benchmarks/recipe_trial.sh
trial lmp_cosine_15k_s1 lmp 1 15000 "15000" --set lr_schedule=cosine &
trial lmp_constant_15k_s1 lmp 1 15000 "15000" &
wait
