#!/usr/bin/env bash
# Reproduce every checkpoint of the packaged "rendered" set (docs/model.md): the four learned methods
# trained on what the rendered robot (Algorithm 2) perceives in the synthetic world's training rooms,
# for bedroom, livingroom, diningroom and "all" (the union of the three), plus a second seed of
# Incremental3D and Baseline 2 per category in seed1/ (for the seed spread in the report).
# Two workers, one torch thread each.
# Usage: bash teleop_sim/data/checkpoints/rendered/train_all.sh [DATA_DIR] [OUT_DIR]
#   DATA_DIR default data/world_big (the world and the perceived sequences are made there when absent);
#   OUT_DIR default: this script's directory (it rewrites the packaged set in place).
# RESUME=1 keeps the models already in OUT (their .pt present) and trains only the others.
# Run from the repository root (it calls `python -m inc3d.cli` / `python -m teleop_sim.cli`).
set -euo pipefail
DATA=${1:-data/world_big}
OUT=${2:-$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)}
PERC="$DATA/perceived/rendered"
ROOMS=${ROOMS:-1000}  # perceived training rooms per category (the packaged set: 1000)
for c in bedroom livingroom diningroom; do
  if [ ! -f "$DATA/relationships_${c}_train.json" ]; then
    python -m teleop_sim.cli world --category "$c" --rooms 2000 --seed 0 --out "$DATA"
  fi
  # resumable: rooms already perceived are skipped
  python -m teleop_sim.cli perceive --data "$DATA" --category "$c" --split val --rooms 100 --out "$PERC" --workers 2 --quiet
  python -m teleop_sim.cli perceive --data "$DATA" --category "$c" --split train --rooms "$ROOMS" --out "$PERC" --workers 2 --quiet
done
epochs() { case "$1" in all) echo "${EPOCHS_ALL:-4}";; *) echo "${EPOCHS:-10}";; esac; }
run() {  # method category seed out; appends "method category seed wall_s" to OUT/train_times.tsv
  local t0=$SECONDS
  python -m inc3d.cli train --data "$DATA" --perceived "$PERC" --category "$2" --method "$1" --epochs "$(epochs "$2")" \
    --seed "$3" --lr 3e-3 --batch-size 8 --max-rooms "$ROOMS" --max-val-rooms 100 --retrieval 0.2 --retrieval-tau 0.1 --out "$4" --no-progress
  printf '%s\t%s\t%s\t%s\n' "$1" "$2" "$3" "$((SECONDS - t0))" >> "$OUT/train_times.tsv"
}
worker() {
  for job in "$@"; do
    IFS=: read -r m c s <<<"$job"; d="$OUT"; [ "$s" = 0 ] || d="$OUT/seed$s"
    if [ "${RESUME:-0}" = 1 ] && [ -f "$d/$m-$c.pt" ]; then continue; fi
    run "$m" "$c" "$s" "$d"
  done
}
worker incremental3d:all:0 incremental3d:livingroom:0 baseline2:livingroom:0 incremental3d:bedroom:0 baseline2:bedroom:0 \
       baseline1:diningroom:0 baseline1:bedroom:0 baseline2:all:0 incremental3d:livingroom:1 baseline2:diningroom:1 incremental3d:diningroom:1 &
worker incremental3d_nocurriculum:all:0 baseline1:all:0 incremental3d_nocurriculum:livingroom:0 incremental3d:diningroom:0 \
       incremental3d_nocurriculum:diningroom:0 baseline2:diningroom:0 incremental3d_nocurriculum:bedroom:0 baseline1:livingroom:0 \
       incremental3d:bedroom:1 baseline2:bedroom:1 baseline2:livingroom:1 &
wait
