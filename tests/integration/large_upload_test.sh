#!/usr/bin/env bash
# Large uploads against a real crirl_server: a Taxi trajectory CSV over
# 4 MiB (gRPC's default message limit) must upload in chunks, be stored with
# its full step count and be re-uploadable idempotently; a server started
# with --max_dataset_mb 1 must refuse it with RESOURCE_EXHAUSTED (the CLI
# maps that code to exit 6, see client/cli/exit_codes.h).
# grpc.health.v1 is probed with grpc_health_probe when installed.
# Usage: large_upload_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 20000 --seed 21 --out "$dir/t"
csv="$dir/t/trajectories.csv"
bytes=$(wc -c <"$csv")
if [ "$bytes" -gt $((4 << 20)) ]; then passed=$((passed+1)); else
  failed=$((failed+1)); echo "FAIL csv-size: $bytes bytes, want > 4 MiB"
fi
steps=$(($(wc -l <"$csv") - 1))  # minus the header line
DATA=(--trajectories "$csv" --features "$dir/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500)

start_server "$dir/big.db" big
S=(--server "$addr" --timeout 120)
check upload 0 "(created): 20000 episodes, $steps steps" -- "$CRIRL" upload "${S[@]}" "${DATA[@]}"
check upload-again 0 "(already stored): 20000 episodes, $steps steps" -- \
  "$CRIRL" upload "${S[@]}" "${DATA[@]}"
dataset=$("$CRIRL" upload "${S[@]}" "${DATA[@]}" --quiet)
job=$("$CRIRL" submit "${S[@]}" --dataset "$dataset")
check submit-on-large 0 "SUCCEEDED" -- "$CRIRL" watch "${S[@]}" --job "$job"
check list 0 "$dataset" -- "$CRIRL" list "${S[@]}" --dataset "$dataset" --all
if command -v grpc_health_probe >/dev/null 2>&1; then
  check health 0 "SERVING" -- grpc_health_probe -addr="$addr"
else
  echo "SKIP health: grpc_health_probe not installed"
fi
stop_server big

start_server "$dir/small.db" small --max_dataset_mb 1
S=(--server "$addr" --timeout 120)
check over-limit 6 "RESOURCE_EXHAUSTED: dataset exceeds the server's limit of 1048576 bytes" -- \
  "$CRIRL" upload "${S[@]}" "${DATA[@]}"
stop_server small

finish
