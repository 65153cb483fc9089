#!/usr/bin/env bash
# The upload row of issue 13 (docs/benchmarks.md, "Upload"): `crirl upload`
# of a finite and a continuous trajectory CSV to a real crirl_server on
# 127.0.0.1:0 with its default embedded SQLite store.
#
# Generates the data once (Taxi: 20000 episodes, expert eps 0.87, seed 1,
# 1.81e6 steps, 35 MB of CSV, 37 MB stored; LQG: 2D, 5200 episodes, 5.2e5
# steps, 55 MB of CSV, 27 MB stored),
# then for each dataset and each of RUNS repetitions starts a fresh server,
# reads its resident set (VmRSS) once it listens, runs the upload under
# /usr/bin/time -v (client wall time, CPU time and peak RSS), and reads the
# server's peak resident set (VmHWM) and CPU time after the upload. Prints
# one line per run:
#   data steps bytes wall_s steps_per_s client_cpu_s server_cpu_s
#   client_MiB server_delta_MiB ratio
# where bytes is the stored size (DatasetInfo.size_bytes), wall_s the whole
# `crirl upload` (parsing, sending, the server's storing), steps_per_s =
# steps / wall_s, server_delta is VmHWM after the upload minus VmRSS before
# it, and ratio = server_delta / bytes. On a loaded machine the CPU columns
# are the comparable ones. (`taxi generate --eps 0.1` samples far shorter
# episodes since the expert was refitted; eps 0.87 gives the 1.81e6
# steps for 20000 episodes.)
#
# With BEFORE_CRIRL and BEFORE_SERVER set (binaries of the baseline), every
# repetition also runs them, so before and after alternate in one session;
# the version is the first column.
# Usage: [BEFORE_CRIRL=.. BEFORE_SERVER=..] upload_throughput.sh crirl crirl_server [RUNS] [WORKDIR]
#   WORKDIR keeps the generated CSVs between invocations (default: a temp
#   directory removed on exit).
set -euo pipefail
CRIRL=$1
SERVER=$2
RUNS=${3:-3}
keep=${4:-}
if [ -n "$keep" ]; then work=$keep; mkdir -p "$work"; else work=$(mktemp -d); fi
pid=""
cleanup() {
  [ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null || true
  if [ -z "$keep" ]; then rm -rf "$work"; fi
}
trap cleanup EXIT

[ -f "$work/taxi/trajectories.csv" ] ||
  "$CRIRL" taxi generate --episodes 20000 --eps 0.87 --seed 1 --out "$work/taxi" >/dev/null
[ -f "$work/lqg/trajectories.csv" ] ||
  "$CRIRL" lqg generate --dim 2 --episodes 5200 --seed 1 --out "$work/lqg" >/dev/null

kib() { sed -n "s/^$2:[[:space:]]*\([0-9]*\) kB/\1/p" "/proc/$1/status"; }
ticks() { awk '{ print $14 + $15 }' "/proc/$1/stat"; }  # utime + stime

run() {  # run VERSION CRIRL SERVER LABEL CSV
  local version=$1 crirl=$2 server=$3 label=$4 csv=$5
  rm -f "$work/bench.db"*
  # The previous run's store is still being written back; without this its
  # writeback lands in this run's commit (fdatasync), whichever version ran.
  sync
  "$server" --listen 127.0.0.1:0 --store "$work/bench.db" --workers 1 \
    >"$work/server.out" 2>"$work/server.err" &
  pid=$!
  local addr=""
  for _ in $(seq 1 300); do
    addr=$(sed -n 's/^listening on //p' "$work/server.out" | head -1)
    [ -n "$addr" ] && break
    sleep 0.1
  done
  [ -n "$addr" ] || { echo "server did not start" >&2; cat "$work/server.err" >&2; exit 1; }
  local before; before=$(kib "$pid" VmRSS)
  local cpu0; cpu0=$(ticks "$pid")
  /usr/bin/time -v "$crirl" upload --server "$addr" --trajectories "$csv" --timeout 0 \
    >"$work/upload.out" 2>"$work/upload.time"
  local peak; peak=$(kib "$pid" VmHWM)
  local cpu1; cpu1=$(ticks "$pid")
  kill -TERM "$pid"; wait "$pid" 2>/dev/null || true; pid=""
  local steps bytes wall client user sys
  steps=$(sed -n 's/.* episodes, \([0-9]*\) steps, .*/\1/p' "$work/upload.out")
  bytes=$(sed -n 's/.* steps, \([0-9]*\) bytes$/\1/p' "$work/upload.out")
  wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$work/upload.time")
  client=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/upload.time")
  user=$(sed -n 's/.*User time (seconds): //p' "$work/upload.time")
  sys=$(sed -n 's/.*System time (seconds): //p' "$work/upload.time")
  awk -v v="$version" -v l="$label" -v n="$steps" -v b="$bytes" -v w="$wall" -v c="$client" \
      -v before="$before" -v peak="$peak" -v user="$user" -v sys="$sys" \
      -v hz="$(getconf CLK_TCK)" -v sc="$((cpu1 - cpu0))" 'BEGIN {
    ccpu = user + sys;
    k = split(w, p, ":"); s = 0; for (i = 1; i <= k; ++i) s = s * 60 + p[i];
    d = (peak - before) * 1024;
    printf "%-6s %-5s %d %d %.2f %.3g %.2f %.2f %.0f %.0f %.2f\n", v, l, n, b, s, n / s, ccpu, sc / hz,
           c / 1024, d / 1048576, d / b }'
}

echo "version data steps bytes wall_s steps_per_s client_cpu_s server_cpu_s client_MiB server_delta_MiB ratio"
for _ in $(seq 1 "$RUNS"); do
  for data in taxi lqg; do
    if [ -n "${BEFORE_CRIRL:-}" ]; then
      run before "$BEFORE_CRIRL" "$BEFORE_SERVER" "$data" "$work/$data/trajectories.csv"
    fi
    run after "$CRIRL" "$SERVER" "$data" "$work/$data/trajectories.csv"
  done
done
