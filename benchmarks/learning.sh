#!/usr/bin/env bash
# The learning comparison behind the README's results table: every method with the same recipe
# (r2wrap.baselines.defaults: the authors' settings, lr 1e-3), 3 seeds, 50 deterministic eval
# episodes every 2500 steps, against the BC-only floor. Two lanes run side by side (2 cores);
# about 50 minutes on this machine (measured 2026-12-14). Tables and plots are copied to benchmarks/results/learning/.
#   bash benchmarks/learning.sh            # all three tasks
#   STEPS_HARD=30000 bash benchmarks/learning.sh
set -euo pipefail
cd "$(dirname "$0")/.."
R2WRAP=${R2WRAP:-.venv/bin/r2wrap}
OUT=${OUT:-runs/learning}
STEPS=${STEPS:-8000}
STEPS_HARD=${STEPS_HARD:-15000}
SEEDS=${SEEDS:-0,1,2}
common=(--seeds "$SEEDS" --eval-every 2500 --eval-episodes 50 --no-progress --set checkpoint_every=0)

lane1() {
  "$R2WRAP" compare metaworld/sweep-into-v3 --methods bconly,r2,stir2,bc --steps "$STEPS_HARD" \
    --out "$OUT/sweep-into-v3" "${common[@]}"
}
lane2() {
  "$R2WRAP" compare metaworld/button-press-v3 --methods bconly,sac,demo,r2,stir2 --steps "$STEPS" \
    --out "$OUT/button-press-v3" "${common[@]}"
  "$R2WRAP" compare metaworld/reach-v3 --methods bconly,r2,stir2 --steps "$STEPS" \
    --out "$OUT/reach-v3" "${common[@]}"
}
lane1 > "$OUT.lane1.log" 2>&1 &
pid1=$!
mkdir -p "$OUT"
lane2 > "$OUT.lane2.log" 2>&1
wait "$pid1"

dest=benchmarks/results/learning
mkdir -p "$dest"
for task in sweep-into-v3 button-press-v3 reach-v3; do
  for f in comparison.md comparison.csv comparison.png; do
    cp "$OUT/$task/$f" "$dest/$task-$f"
  done
done
echo "results in $dest"
