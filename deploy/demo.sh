#!/usr/bin/env bash
# The main job (for now, in-process): generates Taxi expert demonstrations,
# runs CR-IRL on them with the crirl CLI and prints a summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)" --target crirl
out=${CRIRL_DEMO_DIR:-build/demo}
mkdir -p "$out"
for eps in 0 0.1; do
  build/client/crirl taxi generate --episodes 100 --eps "$eps" --seed 1 --out "$out/taxi-eps$eps"
  build/client/crirl solve \
    --trajectories "$out/taxi-eps$eps/trajectories.csv" \
    --features "$out/taxi-eps$eps/features.csv" \
    --num-states 501 --num-actions 6 --absorbing-state 500 --gamma 0.99 --eps "$eps" \
    --out "$out/taxi-eps$eps/result.json" --table "$out/taxi-eps$eps/reward_table.csv"
done
