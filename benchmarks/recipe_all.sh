#!/usr/bin/env bash
# Rerun the recipe grid (results/recipe/trials/recipe_grid.jsonl, gc_mlp_reference.jsonl), two at a time (one per
# core), appending to outputs/recipe/trials.jsonl (and gc_mlp.jsonl); `recipe_report.py --new ... --into NAME` keeps
# them. About 4 hours on this 2-core machine; validation cases only.
#   bash benchmarks/recipe_all.sh            # everything
#   bash benchmarks/recipe_all.sh bc         # only the lines whose name starts with "bc" (gcmlp: the play MLPs)
set -euo pipefail
cd "$(dirname "$0")/.."
export HF_HUB_OFFLINE=1 MUJOCO_GL=egl
PY=${PY:-.venv/bin/python}
T="$PY benchmarks/recipe_trials.py"
G="--steps 3000 --tasks all --cases 4"
R="chunk_size=16 n_action_steps=16 kappa_low=17 min_goal_offset=16 goal_state_difference=true"
TRIALS=(
  # bc on 100 demos of grasp_lift, 2,000 steps, 20 validation cases
  "bc-paper|--policy bc --steps 2000 --cases 20 --set action_space=absolute gripper_head=continuous action_head=logistic_mixture"
  "bc-abs-mse|--policy bc --steps 2000 --cases 20 --set action_head=mse action_space=absolute gripper_head=continuous"
  "bc-abs-mse-s1|--policy bc --steps 2000 --cases 20 --seed 1 --set action_head=mse action_space=absolute gripper_head=continuous"
  "bc-abs-mse-bin|--policy bc --steps 2000 --cases 20 --set action_head=mse action_space=absolute"
  "bc-abs-mse-bin-s1|--policy bc --steps 2000 --cases 20 --seed 1 --set action_head=mse action_space=absolute"
  "bc-rel-mse-bin|--policy bc --steps 2000 --cases 20 --set action_head=mse"
  "bc-rel-mse-bin-s1|--policy bc --steps 2000 --cases 20 --seed 1 --set action_head=mse"
  # gcbc / lmp on 60 minutes of play, 3,000 steps, 4 validation cases of each of the 18 tasks
  "gcbc-paper|--policy gcbc $G --set action_space=absolute gripper_head=continuous action_head=logistic_mixture"
  "gcbc-abs-mix-bin|--policy gcbc $G --set action_space=absolute action_head=logistic_mixture"
  "gcbc-rel-mix-bin|--policy gcbc $G --set action_head=logistic_mixture"
  "gcbc-abs-mse-bin|--policy gcbc $G --set action_head=mse action_space=absolute"
  "gcbc-rel-mse-bin-ctx|--policy gcbc $G --set action_head=mse --variants {\"rnn_context\":32} {\"rnn_context\":8}"
  "gcbc-rel-mse-bin-lr1e-3|--policy gcbc $G --set action_head=mse optimizer_lr=0.001"
  "gcbc-rel-mse-bin-k32-64|--policy gcbc $G --set action_head=mse kappa_low=32 kappa_high=64 --variants {\"rnn_context\":64}"
  "lmp-rel-mse-bin|--policy lmp $G --set action_head=mse"
  "lmp-rel-mse-bin-beta1e-3|--policy lmp $G --set action_head=mse beta=0.001"
  "lmp-rel-mse-bin-beta1e-4|--policy lmp $G --set action_head=mse beta=0.0001"
  # longer: 180 minutes of play, 12,000 steps, validated every 3,000
  "gcbc-rel-mse-bin-180min-curve|--policy gcbc --play-minutes 180 --steps 12000 --tasks all --cases 4 --val-at 3000 6000 9000 --set action_head=mse"
  # action chunks, the MLP policy network, goals at least 16 steps ahead, goal - state
  "gcbc-rel-mse-bin-chunk8|--policy gcbc $G --set chunk_size=8 n_action_steps=8"
  "gcbc-rel-mse-bin-chunk16|--policy gcbc --steps 6000 --val-at 3000 --tasks all --cases 4 --set chunk_size=16 n_action_steps=16"
  "gcbc-mlp|--policy gcbc $G --set policy_network=mlp"
  "gcbc-mlp-chunk16|--policy gcbc --steps 6000 --val-at 3000 --tasks all --cases 4 --set policy_network=mlp chunk_size=16 n_action_steps=16"
  "gcbc-mlp-chunk16-lr1e-3|--policy gcbc $G --set policy_network=mlp chunk_size=16 n_action_steps=16 optimizer_lr=0.001"
  "gcbc-mlp-chunk16-off16|--policy gcbc $G --set policy_network=mlp chunk_size=16 n_action_steps=16 kappa_low=17 min_goal_offset=16"
  "gcbc-rnn-chunk16-off16|--policy gcbc $G --set chunk_size=16 n_action_steps=16 kappa_low=17 min_goal_offset=16"
  "gcbc-mlp-chunk16-off16-diff|--policy gcbc $G --set policy_network=mlp $R"
  "gcbc-rnn-chunk16-off16-diff|--policy gcbc $G --set $R"
  "gcbc-mlp-chunk16-off16-diff-s1-curve|--policy gcbc --steps 9000 --val-at 3000 6000 --tasks all --cases 4 --seed 1 --set policy_network=mlp $R"
  "gcbc-mlp-recipe-lr1e-3-c8|--policy gcbc --steps 6000 --val-at 3000 --tasks all --cases 8 --set policy_network=mlp $R optimizer_lr=0.001"
  "gcbc-mlp-recipe-lr1e-3-emb256-c8|--policy gcbc --steps 6000 --val-at 3000 --tasks all --cases 8 --set policy_network=mlp $R optimizer_lr=0.001 state_embedding_dim=256"
  # the head-to-head that made the recipe lmp's and gcbc's default, and lmp with it
  "gcbc-defaults-9k-c8|--policy gcbc --steps 9000 --val-at 3000 6000 --tasks all --cases 8"
  "gcbc-mlp-recipe-9k-c8|--policy gcbc --steps 9000 --val-at 3000 6000 --tasks all --cases 8 --set policy_network=mlp $R"
  "lmp-mlp-recipe-c8|--policy lmp --steps 3000 --tasks all --cases 8 --set policy_network=mlp $R"
  "gcbc-defaults-9k-c8-s1|--policy gcbc --steps 9000 --val-at 3000 6000 --tasks all --cases 8 --seed 1"
  "gcbc-mlp-recipe-9k-c8-s1|--policy gcbc --steps 9000 --val-at 3000 6000 --tasks all --cases 8 --seed 1 --set policy_network=mlp $R"
)
# The gcbc / lmp trials above compare against the GRU with one action a step (the defaults they ran against).
# Those are pinned first, so each line still means what it measured (its own settings come after and win).
OLD="policy_network=rnn chunk_size=1 n_action_steps=1 kappa_low=16 min_goal_offset=0 goal_state_difference=false \
kappa_high=32 window_sampling=uniform loss_steps=0 continuous_loss_weight=1"
# lmp's own field there (the paper's: recognition over every frame).
OLD_LMP="recognition_stride=1"
# bc's and mtbc's baseline: the same GRU with one action a step.
OLD_DEMO="policy_network=rnn chunk_size=1 n_action_steps=1 loss_steps=0 continuous_loss_weight=1"
# The gcbc / lmp trials of this grid ran against the play defaults that window_start_and_standardisation.jsonl
# replaced, at a constant learning rate: pinned under everything else (a trial's own settings and the pins above
# come after and win).
PRE8="state_embedding_dim=64 standardise_goal_difference=false optimizer_lr=2e-4 relative_targets=reach \
continuous_loss_weight=25 short_window_share=0 loss_steps=16 loss_step_position=uniform lr_schedule=constant"
PRE8_LMP="beta=0.01 replan_every=32"
pin() {  # pin <arguments> <pins...>: put the pins first in the trial's --set
  local args=$1; shift
  if [[ $args == *"--set "* ]]; then echo "${args/--set /--set $* }"; else echo "$args --set $*"; fi
}
play_pins() {  # the PRE8 play defaults for a gcbc / lmp trial, nothing for bc / mtbc
  [[ $1 == *"--policy lmp"* ]] && { echo "$PRE8 $PRE8_LMP"; return; }
  [[ $1 == *"--policy gcbc"* ]] && echo "$PRE8"
  return 0
}
# The NEW trials ran against the play recipe they chose (below): only PRE8 is pinned.
B="--steps 2000 --cases 20"  # bc: 100 demos of one task, 20 validation cases
M="--steps 3000 --tasks all --cases 4"  # mtbc: 100 demos of each task
S3="--steps 3000 --tasks all --cases 8 --set window_sampling=scene_change kappa_high=200 loss_steps=16"
NEW=(
  "gcbc-scene200-cw25-c8|--policy gcbc $S3 continuous_loss_weight=25"
  "gcbc-scene200-cw25-c8-s1|--policy gcbc $S3 continuous_loss_weight=25 --seed 1"
  "gcbc-scene200-cw25-lr1e-3-c8|--policy gcbc $S3 continuous_loss_weight=25 optimizer_lr=0.001"
  "lmp-scene200-cw25-stride4-c8|--policy lmp $S3 continuous_loss_weight=25 recognition_stride=4"
  "gcbc-scene200-cw100-c8|--policy gcbc $S3 continuous_loss_weight=100"
  # the shared recipe (MLP, chunks of 16, 16 loss steps, weight 25) on demos, against the GRU
  "bc-mlp-chunk16-cw25|--policy bc $B"
  "bc-mlp-chunk16-cw25-s1|--policy bc $B --seed 1"
  "bc-mlp-chunk16-cw25-rel|--policy bc $B --set action_space=relative"
  "bc-mlp-chunk16-cw25-shelf|--policy bc $B --task put_in_shelf"
  "bc-gru-shelf|--policy bc $B --task put_in_shelf --set $OLD_DEMO"
  "bc-mlp-chunk16-cw25-rotl|--policy bc $B --task rotate_left"
  "bc-gru-rotl|--policy bc $B --task rotate_left --set $OLD_DEMO"
  "mtbc-mlp-chunk16-cw25|--policy mtbc $M"
  "mtbc-gru|--policy mtbc $M --set $OLD_DEMO"
  "gcbc-recipe-absolute-c8|--policy gcbc --steps 3000 --tasks all --cases 8 --set action_space=absolute"
)
# The plain-MLP references of the README (one line each, ~1 min): what 100 / 400 grasp_lift demos allow.
MLP=(
  "--rel 2" "--rel 2 --dims 0-7,15-21" "--rel 2 --n 400" "--rel 2 --n 400 --dims 0-7,15-21"
  "--rel 2 --noise 0.01" "--rel 2 --noise 0.03" "--rel 2 --drop 0.1" "--rel 2 --drop 0.3"
)
if [[ -z "${1:-}" || "${1:-}" == mlp* ]]; then
  for m in "${MLP[@]}"; do $PY benchmarks/mlp_reference.py $m 2>/dev/null; done
fi
# The goal-conditioned MLP references on play (gc_mlp_reference.py, 3-5 min each): "name|arguments".
GC="$PY benchmarks/gc_mlp_reference.py --steps 10000"
GCMLP=(
  "gcmlp-60-g16-32|--val-at 2000 5000" "gcmlp-60-g1-150|--val-at 2000 5000 --goal-low 1 --goal-high 150"
  "gcmlp-60-30k|--steps 30000 --val-at 10000 20000" "gcmlp-180-30k|--minutes 180 --steps 30000 --val-at 10000 20000"
  "gcmlp-60-g1-32|--goal-low 1 --goal-high 32" "gcmlp-60-g32-64|--goal-low 32 --goal-high 64"
  "gcmlp-60-bins|--head bins" "gcmlp-60-g16-32-c8|--cases 8" "gcmlp-60-g16-64-c8|--cases 8 --goal-high 64"
  "gcmlp-60-nojoints-c8|--cases 8 --keep 0-7,15-29"
  "gcmlp-60-chunk8-exec8-c8|--cases 8 --chunk 8 --exec 8" "gcmlp-60-chunk16-exec8-c8|--cases 8 --chunk 16 --exec 8"
  "gcmlp-60-chunk16-exec16-c8|--cases 8 --chunk 16 --exec 16" "gcmlp-60-chunk8-exec4-c8|--cases 8 --chunk 8 --exec 4"
  "gcmlp-60-chunk32-exec32-c8|--cases 8 --chunk 32 --exec 32"
  "gcmlp-60-chunk16-exec16-c8-s1|--cases 8 --chunk 16 --exec 16 --seed 1"
  "gcmlp-60-chunk16-exec16-c8-fixedscale|--cases 8 --chunk 16 --exec 16 --fixed-scale"
  "gcmlp-60-chunk16-exec16-c8-g1-32|--cases 8 --chunk 16 --exec 16 --goal-low 1 --goal-high 32"
  "gcmlp-60-chunk16-exec16-c8-nodiff|--cases 8 --chunk 16 --exec 16 --no-diff"
  # goals up to the end of the first scene change (--until-event), half or all of the samples
  "gcmlp-60-chunk16-ue200-c8|--cases 8 --chunk 16 --exec 16 --until-event 200"
  "gcmlp-60-chunk16-ue200-c8-s1|--cases 8 --chunk 16 --exec 16 --until-event 200 --seed 1"
  "gcmlp-60-chunk16-ue200-mix05-c8|--cases 8 --chunk 16 --exec 16 --until-event 200 --event-mix 0.5"
  "gcmlp-60-chunk16-ue200-mix05-c8-s1|--cases 8 --chunk 16 --exec 16 --until-event 200 --event-mix 0.5 --seed 1"
  "gcmlp-180-chunk16-ue200-mix05-c8|--minutes 180 --cases 8 --chunk 16 --exec 16 --until-event 200 --event-mix 0.5"
  "gcmlp-180-chunk16-ue200-mix05-c8-s1|--minutes 180 --cases 8 --chunk 16 --exec 16 --until-event 200 --event-mix 0.5 --seed 1"
  "gcmlp-60-chunk16-ue200-mix05-20k-c8|--steps 20000 --cases 8 --chunk 16 --exec 16 --until-event 200 --event-mix 0.5"
  "gcmlp-60-chunk16-ue200-mix05-20k-c8-s1|--steps 20000 --cases 8 --chunk 16 --exec 16 --until-event 200 --event-mix 0.5 --seed 1"
)
if [[ -z "${1:-}" || "${1:-}" == gcmlp* ]]; then
  for g in "${GCMLP[@]}"; do [[ -n "${1:-}" && "${g%%|*}" != "$1"* ]] && continue; $GC ${g#*|} --name "${g%%|*}" 2>/dev/null; done
fi
# `bash benchmarks/recipe_all.sh s8`: the rows of results/recipe/trials/window_start_and_standardisation.jsonl.
S8T="--steps 3000 --tasks all --cases 8 --data-seed 0 --eval-seed 0"
C8="state_embedding_dim=0 optimizer_lr=1e-3 relative_targets=standard continuous_loss_weight=1 short_window_share=0.5"
ST8="$C8 loss_steps=1 loss_step_position=start"
S8=(
  "combo-id-lr1e3-std-mix-s0|--policy gcbc $S8T --seed 0 --set $C8"
  "combo-frames256-s0|--policy gcbc $S8T --seed 0 --batch-size 256 --set $C8 loss_steps=1"
  "combo-start256-s0|--policy gcbc $S8T --seed 0 --batch-size 256 --set $ST8"
  "combo-start256-s1|--policy gcbc $S8T --seed 1 --batch-size 256 --set $ST8"
  "combo-start256-s2|--policy gcbc $S8T --seed 2 --batch-size 256 --set $ST8"
  "combo-start-stddiffnear-s0|--policy gcbc $S8T --seed 0 --batch-size 256 --set $ST8 standardise_goal_difference=true"
  "combo-start-stddiffnear-s1|--policy gcbc $S8T --seed 1 --batch-size 256 --set $ST8 standardise_goal_difference=true"
  "combo-start-stddiffnear-s2|--policy gcbc $S8T --seed 2 --batch-size 256 --set $ST8 standardise_goal_difference=true"
  "lmp-combo-start-stddiffnear-s0|--policy lmp $S8T --seed 0 --batch-size 256 --set $ST8 standardise_goal_difference=true --variants {\"replan_every\":16} {\"replan_every\":16,\"plan_sampling\":\"mean\"}"
  "lmp-combo-start-stddiffnear-s1|--policy lmp $S8T --seed 1 --batch-size 256 --set $ST8 standardise_goal_difference=true"
  "lmp-start-beta0.05-s0|--policy lmp $S8T --seed 0 --batch-size 256 --set $ST8 standardise_goal_difference=true beta=0.05 --variants {\"replan_every\":16}"
  "lmp-start-beta0.05-s1|--policy lmp $S8T --seed 1 --batch-size 256 --set $ST8 standardise_goal_difference=true beta=0.05 --variants {\"replan_every\":16}"
  "lmp-start-beta0.05-s2|--policy lmp $S8T --seed 2 --batch-size 256 --set $ST8 standardise_goal_difference=true beta=0.05 --variants {\"replan_every\":16}"
  "lmp-start-beta0.1-replan16-s0|--policy lmp $S8T --seed 0 --batch-size 256 --set $ST8 standardise_goal_difference=true replan_every=16 beta=0.1"
  "lmp-start-beta0.1-replan16-s1|--policy lmp $S8T --seed 1 --batch-size 256 --set $ST8 standardise_goal_difference=true replan_every=16 beta=0.1"
)
R8="$PY benchmarks/gc_mlp_reference.py --steps 3000 --cases 8 --chunk 16 --exec 16 --until-event 200 --event-mix 0.5"
S8REF=(
  "ref-s2|--seed 2" "ref-s3|--seed 3" "ref-nofloor-s0|--std-floor 1e-8"
  "ref-probemix-s0|--probe-mix" "ref-probemix-s1|--probe-mix --seed 1"
  "ref-statenorm-s0|--state-norm --std-floor 1e-8" "ref-statenorm-s1|--state-norm --std-floor 1e-8 --seed 1"
  "ref-statenorm-floor-s0|--state-norm --std-floor 1e-3" "ref-fixedmix-s0|--fixed-mix"
)
if [[ "${1:-}" == s8* ]]; then
  for g in "${S8REF[@]}"; do $R8 ${g#*|} --name "${g%%|*}" 2>/dev/null; done
  for t in "${S8[@]}"; do
    args=${t#*|}
    echo "== ${t%%|*}"; $T $(pin "$args" "$(play_pins "$args")") --name "${t%%|*}" 2>/dev/null
  done
  exit 0
fi
run() {
  local name=${1%%|*} args=${1#*|}
  if [[ ${2:-} != new ]]; then
    local pins=$OLD
    [[ $args == *"--policy lmp"* ]] && pins="$OLD $OLD_LMP"
    [[ $args == *"--policy bc"* || $args == *"--policy mtbc"* ]] && pins=$OLD_DEMO
    args=$(pin "$args" "$pins")
  fi
  local play; play=$(play_pins "$args")
  [[ -n $play ]] && args=$(pin "$args" "$play")
  echo "== $name"; $T $args --name "$name" 2>/dev/null
}
pids=()
for t in "${TRIALS[@]}" "${NEW[@]/#/new:}"; do
  [[ -n "${1:-}" && "${t#new:}" != "$1"* ]] && continue
  if [[ $t == new:* ]]; then run "${t#new:}" new & else run "$t" & fi
  pids+=($!)
  if (( ${#pids[@]} == 2 )); then wait "${pids[0]}"; pids=("${pids[1]}"); fi
done
wait
