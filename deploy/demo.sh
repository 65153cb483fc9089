#!/usr/bin/env bash
# The main job: builds crirl, starts crirl_server on its embedded default
# store (SQLite, WAL) and makes a demo round trip through the gRPC API:
# generate Taxi expert demonstrations (eps 0 and 0.1), upload them, run
# CR-IRL jobs remotely, watch them and fetch the reward tables.
# Outputs in build/demo/ (override with CRIRL_DEMO_DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)" --target crirl crirl_server
out=${CRIRL_DEMO_DIR:-build/demo}
mkdir -p "$out"

build/server/crirl_server --listen 127.0.0.1:0 --store "$out/crirl.db" \
  >"$out/server.out" 2>"$out/server.log" &
server_pid=$!
trap 'kill -TERM "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true' EXIT
addr=""
for _ in $(seq 1 100); do
  addr=$(sed -n 's/^listening on //p' "$out/server.out" | head -1)
  [ -n "$addr" ] && break
  sleep 0.1
done
[ -n "$addr" ] || { echo "server did not start:"; cat "$out/server.log"; exit 1; }
echo "crirl_server listening on $addr (store $out/crirl.db)"

for eps in 0 0.1; do
  dir="$out/taxi-eps$eps"
  build/client/crirl taxi generate --episodes 100 --eps "$eps" --seed 1 --out "$dir"
  build/client/crirl run --server "$addr" \
    --trajectories "$dir/trajectories.csv" --features "$dir/features.csv" \
    --num-states 501 --num-actions 6 --absorbing-state 500 --gamma 0.99 --eps "$eps" \
    --out "$dir/result.json" --table "$dir/reward_table.csv"
done
build/client/crirl list --server "$addr"
