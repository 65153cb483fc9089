#!/usr/bin/env bash
# Soak of the SQLite store under a running server: JOBS Taxi-100 jobs (eps
# 0.1, tr-proj) in batches of 100 through one crirl_server, the WAL's size
# sampled every 0.2 s throughout, and after each batch the finished jobs
# older than the last KEEP deleted (so the data kept stays bounded). Prints
# the largest WAL seen, the database file's size after each batch and at
# the end, and the wall time. Not a test: docs/operations.md reports it.
# Usage: bench/soak_store.sh BUILD_DIR [JOBS=2000] [KEEP=200]
set -euo pipefail
build=${1:?usage: soak_store.sh BUILD_DIR [JOBS] [KEEP]}
jobs=${2:-2000}
keep=${3:-200}
crirl="$build/client/crirl"
server="$build/server/crirl_server"
dir=$(mktemp -d /tmp/crirl-soak.XXXXXX)
trap 'kill $sampler $spid 2>/dev/null; wait 2>/dev/null; rm -rf "$dir"' EXIT

"$crirl" taxi generate --episodes 100 --eps 0.1 --seed 3 --out "$dir/t" >/dev/null
"$server" --listen 127.0.0.1:0 --store "$dir/crirl.db" --workers 2 >"$dir/out" 2>"$dir/err" &
spid=$!
for _ in $(seq 1 100); do
  addr=$(sed -n 's/^listening on //p' "$dir/out" | head -1); [ -n "$addr" ] && break; sleep 0.1
done
dataset=$("$crirl" upload --server "$addr" --quiet --trajectories "$dir/t/trajectories.csv" \
  --features "$dir/t/features.csv" --num-states 501 --num-actions 6 --absorbing-state 500)

( max=0
  while true; do
    s=$(stat -c %s "$dir/crirl.db-wal" 2>/dev/null || echo 0)
    [ "$s" -gt "$max" ] && max=$s && echo "$max" > "$dir/wal-max"
    sleep 0.2
  done ) &
sampler=$!

start=$(date +%s.%N)
submitted=0
while [ "$submitted" -lt "$jobs" ]; do
  for _ in $(seq 1 100); do
    "$crirl" submit --server "$addr" --dataset "$dataset" --eps 0.1 >/dev/null
    submitted=$((submitted + 1))
  done
  while "$crirl" list --server "$addr" --all --json | grep -qE '"state": ?"(JOB_STATE_)?(QUEUED|RUNNING)"'; do
    sleep 0.5
  done
  # Keep the newest $keep jobs (ids increase with creation time).
  "$crirl" list --server "$addr" --all --json | grep -oE '"(job_id|jobId)": ?"job-[0-9a-f]+"' |
    grep -oE 'job-[0-9a-f]+' | sort | head -n -"$keep" |
    while read -r id; do "$crirl" jobs delete --server "$addr" "$id" >/dev/null; done
  printf 'after %5d jobs: db %8d bytes, wal %8d bytes, largest wal so far %8d bytes\n' \
    "$submitted" "$(stat -c %s "$dir/crirl.db")" "$(stat -c %s "$dir/crirl.db-wal" 2>/dev/null || echo 0)" \
    "$(cat "$dir/wal-max" 2>/dev/null || echo 0)"
done
end=$(date +%s.%N)
succeeded=$("$crirl" list --server "$addr" --all --state succeeded --json | grep -cE 'job-[0-9a-f]+' || true)
echo "jobs: $submitted submitted, $succeeded succeeded and kept (keep = $keep)"
echo "largest WAL: $(cat "$dir/wal-max") bytes; final db: $(stat -c %s "$dir/crirl.db") bytes"
echo "wall: $(echo "$end - $start" | bc) s"
