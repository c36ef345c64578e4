#!/usr/bin/env bash
# Reproduce every checkpoint of the packaged "oracle" set (docs/model.md). Two workers, one torch
# thread each.
# Usage: bash teleop_sim/data/checkpoints/oracle/train_all.sh [DATA_DIR] [OUT_DIR]
#   DATA_DIR default data/world_big (made here when absent); OUT_DIR default: this script's directory,
#   i.e. it rewrites the packaged set in place (give another directory to compare first).
# Run from the repository root (it calls `python -m inc3d.cli`, so it needs no installed entry point).
set -euo pipefail
DATA=${1:-data/world_big}
OUT=${2:-$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)}
if [ ! -f "$DATA/relationships_diningroom_train.json" ]; then
  for c in bedroom livingroom diningroom; do
    teleop-sim world --category "$c" --rooms 2000 --seed 0 --out "$DATA"
  done
fi
epochs() { case "$1" in bedroom) echo 20;; diningroom) echo 16;; livingroom) echo 12;; *) echo 12;; esac; }
run() {  # method category
  python -m inc3d.cli train --data "$DATA" --category "$2" --method "$1" --epochs "$(epochs "$2")" --seed 0 \
    --lr 3e-3 --batch-size 8 --max-val-rooms 100 --retrieval 0.2 --retrieval-tau 0.1 --relation-pool off --out "$OUT" --no-progress
}
worker() { for job in "$@"; do run "${job%%:*}" "${job##*:}"; done; }
worker incremental3d:livingroom baseline2:livingroom incremental3d:bedroom baseline2:bedroom \
       baseline1:diningroom baseline1:bedroom &
worker incremental3d_nocurriculum:livingroom incremental3d:diningroom incremental3d_nocurriculum:diningroom \
       baseline2:diningroom incremental3d_nocurriculum:bedroom baseline1:livingroom &
wait
