#!/usr/bin/env bash
# Crash recovery of crirl_server: three jobs are queued on one worker (a slow
# tr-heu one first, on 8000 expert episodes), the server is killed with SIGKILL while the first one
# runs, and restarted on the same store (new port). Every job must then
# finish SUCCEEDED (the interrupted one re-queued, attempts 2), the dataset
# must still be stored, and each result table must be byte-identical to the
# same job spec run without interruption (a fresh server for tr-heu,
# `crirl solve` in-process for the tr-proj ones).
# Usage: restart_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

# 8000 episodes: tr-heu on them takes ~4 s of CPU (0.2 s on 100 episodes
# since its Lanczos path, too short to be killed while it runs).
check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 8000 --seed 11 --out "$dir/t"
DATA=(--trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500)
SLOW=(--criterion tr-heu --definiteness-ratio 0.5)
PROJ2=(--eps 0.1)

# --- first server: queue three jobs, SIGKILL while the slow one runs.
start_server "$dir/crirl.db" first
S=(--server "$addr" --timeout 60)
dataset=$("$CRIRL" upload "${S[@]}" "${DATA[@]}" --quiet)
j1=$("$CRIRL" submit "${S[@]}" --dataset "$dataset" "${SLOW[@]}")
j2=$("$CRIRL" submit "${S[@]}" --dataset "$dataset")
j3=$("$CRIRL" submit "${S[@]}" --dataset "$dataset" "${PROJ2[@]}")
if [ -z "$dataset" ] || [ -z "$j1" ] || [ -z "$j2" ] || [ -z "$j3" ]; then
  echo "FAIL upload/submit: dataset '$dataset', jobs '$j1' '$j2' '$j3'"
  echo "$passed passed, $((failed+1)) failed"; exit 1
fi
running=0
for _ in $(seq 1 600); do
  if "$CRIRL" status "${S[@]}" --job "$j1" 2>/dev/null | grep -q "state: RUNNING"; then
    running=1; break
  fi
  sleep 0.05
done
# The crash must hit the slow job while it runs (and before the others ran).
before=$("$CRIRL" list "${S[@]}" --all 2>&1)
kill -KILL "$server_pid"; wait "$server_pid" 2>/dev/null; server_pid=""
if [ "$running" -eq 1 ] && ! grep -q "SUCCEEDED" <<<"$before"; then passed=$((passed+1)); else
  failed=$((failed+1)); echo "FAIL killed-while-running: running=$running, jobs:"; echo "$before"
fi

# --- restart on the same store (new port): everything resumes.
start_server "$dir/crirl.db" second
S=(--server "$addr" --timeout 120)
for j in "$j1" "$j2" "$j3"; do
  check "watch-$j" 0 "SUCCEEDED" -- "$CRIRL" watch "${S[@]}" --job "$j"
  check "status-$j" 0 "state: SUCCEEDED" -- "$CRIRL" status "${S[@]}" --job "$j"
  check "result-$j" 0 "" -- "$CRIRL" result "${S[@]}" --job "$j" --table "$dir/$j.csv"
done
check requeued-attempts 0 "attempts: 2" -- "$CRIRL" status "${S[@]}" --job "$j1"
check dataset-kept 0 "already stored" -- "$CRIRL" upload "${S[@]}" "${DATA[@]}"
check dataset-jobs 0 "$j3" -- "$CRIRL" list "${S[@]}" --dataset "$dataset" --all
check all-succeeded 0 "3" -- bash -c "'$CRIRL' list --server '$addr' --state succeeded --all | tail -n +2 | wc -l"
stop_server second

# --- references, uninterrupted.
start_server "$dir/fresh.db" fresh
S=(--server "$addr" --timeout 120)
check fresh-run 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" "${DATA[@]}" "${SLOW[@]}" --quiet \
  --table "$dir/ref1.csv"
stop_server fresh
check solve-2 0 "ECO-Q" -- "$CRIRL" solve "${DATA[@]}" --table "$dir/ref2.csv"
check solve-3 0 "ECO-Q" -- "$CRIRL" solve "${DATA[@]}" "${PROJ2[@]}" --table "$dir/ref3.csv"
check cmp-tr-heu 0 "" -- cmp "$dir/$j1.csv" "$dir/ref1.csv"
check cmp-tr-proj 0 "" -- cmp "$dir/$j2.csv" "$dir/ref2.csv"
check cmp-tr-proj-eps 0 "" -- cmp "$dir/$j3.csv" "$dir/ref3.csv"
check table-rows 0 "502" -- bash -c "wc -l < '$dir/$j1.csv'"

finish
