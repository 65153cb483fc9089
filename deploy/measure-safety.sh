#!/usr/bin/env bash
# The figures of docs/operations.md "Safety figures": cancel latency of a
# running job per kind, SIGTERM drain with a long job running, the refusal of
# a 50000-state one-step job, and a second server on the same store.
#   deploy/measure-safety.sh [build dir]      (default build)
# Needs crirl and crirl_server built in the build dir.
set -u
B=${1:-build}
CRIRL=$PWD/$B/client/crirl
SERVER=$PWD/$B/server/crirl_server
source "$(dirname "$0")/../tests/integration/lib.sh"
now_ms() { date +%s%3N; }

"$CRIRL" taxi generate --episodes 8000 --seed 5 --out "$dir/t" >/dev/null
DATA=(--trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500)
start_server "$dir/crirl.db" server --workers 1 --shutdown-grace-seconds 5
S=(--server "$addr" --timeout 60)
dataset=$("$CRIRL" upload "${S[@]}" "${DATA[@]}" --quiet)

# wait_state JOB STATE: polls every 10 ms; prints the ms it waited. Gives up
# when the job ends in another state (a job that finished before its cancel).
wait_state() {
  local t0 out; t0=$(now_ms)
  for _ in $(seq 1 6000); do
    out=$("$CRIRL" status "${S[@]}" --job "$1" 2>/dev/null)
    grep -q "state: $2" <<<"$out" && break
    grep -qE "state: (SUCCEEDED|FAILED|CANCELLED)" <<<"$out" && { echo "ended $(sed -n 's/.*state: \([A-Z]*\).*/\1/p' <<<"$out" | head -1) instead of $2" >&2; break; }
    sleep 0.01
  done
  echo $(( $(now_ms) - t0 ))
}

for kind in "tr-heu --definiteness-ratio 0.5 --eps 0.1" "tr-opt --eps 0.1" "tr-proj --eps 0.1 --solver dense"; do
  # shellcheck disable=SC2086
  job=$("$CRIRL" submit "${S[@]}" --dataset "$dataset" --criterion $kind)
  wait_state "$job" RUNNING >/dev/null
  sleep 1.5  # well inside a phase
  phase=$("$CRIRL" status "${S[@]}" --job "$job" | sed -n 's/.*(phase \([a-z_]*\).*/\1/p')
  t0=$(now_ms)
  "$CRIRL" cancel "${S[@]}" --job "$job" >/dev/null
  waited=$(wait_state "$job" CANCELLED)
  echo "cancel $kind (phase $phase): CANCELLED $(( $(now_ms) - t0 )) ms after CancelJob"
done

# A continuous job on 1e6 samples (1D LQG, 10000 episodes x 100 steps),
# uploaded and submitted by the example client; cancelled once it runs.
REMOTE=$PWD/$B/client/continuous_remote
if [ -x "$REMOTE" ]; then
  "$REMOTE" "$addr" lqg 10000 >"$dir/remote.out" 2>&1 &
  remote_pid=$!
  cjob=""
  for _ in $(seq 1 3000); do
    cjob=$("$CRIRL" list "${S[@]}" --state running 2>/dev/null | grep -o 'job-[0-9a-f]*' | head -1)
    [ -n "$cjob" ] && break
    sleep 0.05
  done
  # Into phase eco_r (the kNN operator, then the projector), then 1.5 s on:
  # at 1e6 samples that is inside the projector's transient-block LU.
  for _ in $(seq 1 3000); do
    "$CRIRL" status "${S[@]}" --job "$cjob" 2>/dev/null | grep -q "phase eco_r" && break
    sleep 0.05
  done
  sleep 1.5
  phase=$("$CRIRL" status "${S[@]}" --job "$cjob" | sed -n 's/.*(phase \([a-z_]*\).*/\1/p')
  t0=$(now_ms)
  "$CRIRL" cancel "${S[@]}" --job "$cjob" >/dev/null
  wait_state "$cjob" CANCELLED >/dev/null
  echo "cancel continuous 1e6 samples (phase $phase): CANCELLED $(( $(now_ms) - t0 )) ms after CancelJob"
  wait "$remote_pid"
fi

job=$("$CRIRL" submit "${S[@]}" --dataset "$dataset" --criterion tr-heu --definiteness-ratio 0.5)
wait_state "$job" RUNNING >/dev/null
sleep 1.5
t0=$(now_ms)
kill -TERM "$server_pid"; wait "$server_pid"; rc=$?; server_pid=""
echo "SIGTERM with a running tr-heu job: exit $rc after $(( $(now_ms) - t0 )) ms (grace 5 s)"

start_server "$dir/crirl.db" second
S=(--server "$addr" --timeout 60)
"$CRIRL" status "${S[@]}" --job "$job" | grep -E "state|attempts"
"$SERVER" --listen 127.0.0.1:0 --store "$dir/crirl.db" >/dev/null 2>"$dir/third.err"
echo "second server on the same store: exit $? ($(grep -o 'is in use.*' "$dir/third.err"))"

printf 'episode,t,state,action\n0,0,7,1\n' > "$dir/one.csv"
t0=$(now_ms)
big=$("$CRIRL" upload "${S[@]}" --trajectories "$dir/one.csv" --num-states 50000 --num-actions 4 --quiet)
out=$("$CRIRL" submit "${S[@]}" --dataset "$big" 2>&1)
echo "50000-state one-step upload + submit: $(( $(now_ms) - t0 )) ms, server VmHWM $(grep VmHWM /proc/$server_pid/status | awk '{print $2, $3}')"
echo "  $out" | cut -c1-240
kill -TERM "$server_pid"; wait "$server_pid"; server_pid=""
