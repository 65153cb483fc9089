#!/usr/bin/env bash
# End-to-end test of the remote CLI against a real crirl_server: the server
# starts on port 0 with a temp store (its real port read from the
# "listening on HOST:PORT" line), `crirl run` solves generated Taxi data
# remotely, the other subcommands and their documented exit codes are
# checked, and SIGTERM must shut the server down cleanly (exit 0).
# Usage: remote_cli_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

start_server "$dir/crirl.db" server
S=(--server "$addr" --timeout 60)

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 100 --seed 5 --out "$dir/t"
DATA=(--trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500)
check run 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" "${DATA[@]}" --out "$dir/r.json" \
  --table "$dir/r.csv"
check run-summary 0 "ECO-Q: policy rank" -- "$CRIRL" run "${S[@]}" "${DATA[@]}"
check result-json 0 '"format": "crirl.finite_result.v1"' -- cat "$dir/r.json"
check table-rows 0 "502" -- bash -c "wc -l < '$dir/r.csv'"
# The remote table is the one `crirl solve` computes in-process.
check local-solve 0 "ECO-Q" -- "$CRIRL" solve "${DATA[@]}" --table "$dir/local.csv"
check remote-equals-local 0 "" -- cmp "$dir/r.csv" "$dir/local.csv"

check upload-again 0 "already stored" -- "$CRIRL" upload "${S[@]}" "${DATA[@]}"
dataset=$("$CRIRL" upload "${S[@]}" "${DATA[@]}" --quiet)
job=$("$CRIRL" submit "${S[@]}" --dataset "$dataset" --request-id cli-1)
check submit-idempotent 0 "$job" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --request-id cli-1
check watch 0 "SUCCEEDED" -- "$CRIRL" watch "${S[@]}" --job "$job"
check status 0 "state: SUCCEEDED" -- "$CRIRL" status "${S[@]}" "$job"
check list 0 "$job" -- "$CRIRL" list "${S[@]}" --state succeeded --all
check result-csv 0 "state,a0,a1,a2,a3,a4,a5" -- "$CRIRL" result "${S[@]}" --job "$job" --format csv
printf 'state,action\n0,0\n17,5\n500,1\n' >"$dir/points.csv"
check reward-eval 0 "17,5," -- "$CRIRL" reward eval "${S[@]}" --job "$job" --points "$dir/points.csv"
check cancel-finished 0 "SUCCEEDED" -- "$CRIRL" cancel "${S[@]}" --job "$job"

check status-unknown 3 "NOT_FOUND" -- "$CRIRL" status "${S[@]}" --job job-0000000000000000
check result-unknown 3 "NOT_FOUND" -- "$CRIRL" result "${S[@]}" --job job-0000000000000000
check submit-unknown-dataset 3 "NOT_FOUND" -- "$CRIRL" submit "${S[@]}" --dataset sha256:00
check request-id-reuse 3 "ALREADY_EXISTS" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" \
  --request-id cli-1 --eps 0.1
check bad-gamma 3 "gamma" -- "$CRIRL" upload "${S[@]}" "${DATA[@]}" --gamma 1.5
check bad-absorbing 3 "INVALID_ARGUMENT: header.finite.absorbing_state" -- "$CRIRL" upload \
  "${S[@]}" --trajectories "$dir/t/trajectories.csv" --num-states 501 --num-actions 6 \
  --absorbing-state 900
check bad-points 3 "nope.csv" -- "$CRIRL" reward eval "${S[@]}" --job "$job" \
  --points "$dir/nope.csv"
check bad-state 3 "--state" -- "$CRIRL" list "${S[@]}" --state nope
check unavailable 5 "UNAVAILABLE" -- "$CRIRL" status --server 127.0.0.1:1 --job "$job"
check usage 2 "" -- "$CRIRL" status "${S[@]}"

stop_server server
finish
