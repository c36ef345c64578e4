#!/usr/bin/env bash
# Reproduce every committed checkpoint (docs/model.md). Two workers, one torch thread each.
# Usage: bash checkpoints/train_all.sh [DATA_DIR]   (default data/world_big)
set -euo pipefail
DATA=${1:-data/world_big}
if [ ! -f "$DATA/relationships_diningroom_train.json" ]; then
  for c in bedroom livingroom diningroom; do
    teleop-sim world --category "$c" --rooms 2000 --seed 0 --out "$DATA"
  done
fi
EPOCHS=${EPOCHS:-12}
run() {  # method category
  inc3d train --data "$DATA" --category "$2" --method "$1" --epochs "$EPOCHS" --seed 0 \
    --lr 3e-3 --batch-size 8 --max-minutes 3 --out checkpoints --no-progress
}
worker() { for job in "$@"; do run ${job/:/ }; done; }
worker incremental3d:livingroom baseline2:livingroom incremental3d:bedroom baseline2:bedroom \
       baseline1:diningroom baseline1:bedroom &
worker incremental3d_nocurriculum:livingroom incremental3d:diningroom incremental3d_nocurriculum:diningroom \
       baseline2:diningroom incremental3d_nocurriculum:bedroom baseline1:livingroom &
wait
