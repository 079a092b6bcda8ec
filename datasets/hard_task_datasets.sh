#!/usr/bin/env bash
# The harder few-demo tasks of IBRL / MoDem (Meta-World assembly, box-close,
# coffee-push, stick-pull). Builds 100-episode expert datasets (Meta-World's scripted policies, seed 0,
# successful episodes kept) and records each expert's success rate, measured over the episodes the build
# played (`expert success rate S (kept/played)` in the output). The datasets are not shipped (about
# 3 MB each); train with `--demos r2wrap/metaworld-<task>/expert-v0 --set demo_episodes=3` (or 10).
#   bash datasets/hard_task_datasets.sh              # to $MINARI_DATASETS_PATH, else ~/.minari/datasets
#   OUT=some/folder bash datasets/hard_task_datasets.sh
set -euo pipefail
cd "$(dirname "$0")/.."
R2WRAP=${R2WRAP:-.venv/bin/r2wrap}
out=()
if [ -n "${OUT:-}" ]; then out=(--out "$OUT"); fi
log=datasets/hard_task_experts.txt
: > "$log"
for task in assembly-v3 box-close-v3 coffee-push-v3 stick-pull-v3; do
  "$R2WRAP" datasets build "metaworld/$task" --episodes 100 --seed 0 --force --no-progress "${out[@]}" 2>/dev/null \
    | grep '^wrote' | sed -E 's/ to [^:]+:/:/' | tee -a "$log"
done
