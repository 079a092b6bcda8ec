#!/usr/bin/env bash
# Fewer demonstrations make the BC floor lower, so RL has room to prove itself: sweep-into-v3 with
# only the first 10 of the 100 shipped expert episodes, BC-only vs STIR², 2 seeds.
# About 13 minutes on one core. Tables and plots go to benchmarks/results/learning/.
set -euo pipefail
cd "$(dirname "$0")/.."
R2WRAP=${R2WRAP:-.venv/bin/r2wrap}
OUT=${OUT:-runs/learning-few}
"$R2WRAP" compare metaworld/sweep-into-v3 --methods bconly,stir2 --seeds "${SEEDS:-0,1}" \
  --steps "${STEPS:-15000}" --eval-every 2500 --eval-episodes 50 --no-progress \
  --set checkpoint_every=0 --set demo_episodes=10 --out "$OUT/sweep-into-v3"
dest=benchmarks/results/learning
mkdir -p "$dest"
for f in comparison.md comparison.csv comparison.png; do
  cp "$OUT/sweep-into-v3/$f" "$dest/sweep-into-v3-10demos-$f"
done
echo "results in $dest"
