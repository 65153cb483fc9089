#!/usr/bin/env bash
# Throughput of crirl_server replicas on one PostgreSQL, and the store's
# overhead per job against SQLite (docs/operations.md, "Figures").
#
# Starts its own PostgreSQL 15 (tests/support/postgres.sh, fsync on, like a
# real deployment), generates Taxi-100 demonstrations (100 episodes, seed
# 11), and for each configuration submits JOBS tr-proj jobs (eps 0) and
# times from the first submission to the last SUCCEEDED:
#   sqlite x1   one replica on an SQLite file
#   pg x1/2/3   1, 2, 3 replicas on one fresh database
# every replica with --workers 1. Prints one line per configuration:
#   config replicas jobs seconds jobs_per_min seconds_per_job
# Usage: replicas_throughput.sh crirl crirl_server tests/support/postgres.sh [JOBS]
set -euo pipefail
CRIRL=$1
SERVER=$2
PG=$3
JOBS=${4:-12}
work=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  PG_FSYNC=on bash "$PG" stop "$work/pg" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

PG_FSYNC=on bash "$PG" start "$work/pg" >/dev/null
[ -f "$work/pg/skipped" ] && { cat "$work/pg/skipped"; exit 1; }
"$CRIRL" taxi generate --episodes 100 --seed 11 --out "$work/t" >/dev/null
DATA=(--trajectories "$work/t/trajectories.csv" --features "$work/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500)

start() {  # start STORE NAME -> appends pid, sets last_addr
  "$SERVER" --listen 127.0.0.1:0 --store "$1" --workers 1 >"$work/$2.out" 2>"$work/$2.err" &
  pids+=($!)
  last_addr=""
  for _ in $(seq 1 300); do
    last_addr=$(sed -n 's/^listening on //p' "$work/$2.out" | head -1)
    [ -n "$last_addr" ] && return 0
    sleep 0.1
  done
  echo "server $2 did not start" >&2; cat "$work/$2.err" >&2; exit 1
}

stop_all() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
  pids=()
}

run() {  # run CONFIG REPLICAS STORE
  local config=$1 n=$2 store=$3 addrs=()
  for r in $(seq 1 "$n"); do start "$store" "$config-$r"; addrs+=("$last_addr"); done
  local dataset; dataset=$("$CRIRL" upload --server "${addrs[0]}" "${DATA[@]}" --quiet)
  local t0; t0=$(date +%s.%N)
  local ids=()
  for i in $(seq 1 "$JOBS"); do
    ids+=("$("$CRIRL" submit --server "${addrs[$((i % n))]}" --dataset "$dataset")")
  done
  for j in "${ids[@]}"; do "$CRIRL" watch --server "${addrs[0]}" --job "$j" --timeout 0 >/dev/null; done
  local t1; t1=$(date +%s.%N)
  local ok; ok=$("$CRIRL" list --server "${addrs[0]}" --state succeeded --all | wc -l)
  stop_all
  awk -v c="$config" -v n="$n" -v j="$JOBS" -v ok="$ok" -v t0="$t0" -v t1="$t1" 'BEGIN {
    s = t1 - t0; printf "%-8s %d %d/%d %.1f %.1f %.2f\n", c, n, ok, j, s, 60 * j / s, s / j }'
}

echo "config replicas succeeded seconds jobs_per_min seconds_per_job"
run sqlite 1 "$work/bench.db"
for n in 1 2 3; do
  dsn=$(bash "$PG" createdb "$work/pg" "bench_$n")
  run pg "$n" "$dsn"
done
