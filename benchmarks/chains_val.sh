#!/bin/bash
# The study's lmp, gcbc and mtbc (the checkpoints it picked, from <work>/eval/<policy>.json) on 100 validation
# chains, with the chain cases of the source tree at <repo> (default: this checkout), written to <out>/<policy>.
# Sixteenth session: run once from this tree and once from a worktree of 38d7bdb to compare the chain cases before
# and after the expert's tidy-up and the one-part rule (results/recipe/README.md, "Sixteenth session").
#   bash benchmarks/chains_val.sh outputs/reproduce/state16 outputs/chains_val_new
#   git worktree add /tmp/c 38d7bdb && bash benchmarks/chains_val.sh outputs/reproduce/state16 outputs/chains_val_old /tmp/c
set -euo pipefail
WORK=$(realpath "$1"); OUT=$(realpath -m "$2"); REPO=$(realpath "${3:-$(dirname "$0")/..}")
PY=$(realpath "$(dirname "$0")/../.venv/bin/python")
mkdir -p "$OUT"
for name in lmp gcbc mtbc; do
  ck=$("$PY" -c "import json, sys; print(json.load(open(sys.argv[1]))[0]['checkpoint'])" "$WORK/eval/$name.json")
  (cd "$REPO" && HF_HUB_OFFLINE=1 MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH="$REPO" "$PY" -m lerobot_lfp.cli eval \
    --policy.path="$ck" --env.type=playground --env.cameras=[] --env.split=val --eval.batch_size=10 --chains=100 \
    --output_dir="$OUT/$name" > "$OUT/$name.log" 2>&1)
  echo "$name: $(grep -o 'average length [0-9.]* of 5 (95% CI [0-9.-]*' "$OUT/$name.log" | tail -1)"
done
