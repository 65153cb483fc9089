#!/usr/bin/env bash
# End-to-end test of the remote CLI against a real crirl_server: the server
# starts on port 0 with a temp store (its real port read from the
# "listening on HOST:PORT" line), `crirl run` solves generated Taxi data
# remotely, the other subcommands and their documented exit codes are
# checked, and SIGTERM must shut the server down cleanly (exit 0).
# Usage: remote_cli_test.sh path/to/crirl path/to/crirl_server
set -u
CRIRL=$1
SERVER=$2
dir=$(mktemp -d)
server_pid=""
cleanup() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then kill -KILL "$server_pid"; fi
  rm -rf "$dir"
}
trap cleanup EXIT
passed=0; failed=0
check() {  # name expected_exit expected_substring -- command...
  local name=$1 want=$2 sub=$3; shift 4
  local out; out=$("$@" 2>&1); local rc=$?
  if [ "$rc" -eq "$want" ] && grep -qF -- "$sub" <<<"$out"; then
    passed=$((passed+1))
  else
    failed=$((failed+1)); echo "FAIL $name: exit $rc (want $want, output containing '$sub'), output:"
    echo "$out" | tail -8
  fi
}

"$SERVER" --listen 127.0.0.1:0 --store "$dir/crirl.db" --workers 1 \
  >"$dir/server.out" 2>"$dir/server.err" &
server_pid=$!
addr=""
for _ in $(seq 1 300); do
  addr=$(sed -n 's/^listening on //p' "$dir/server.out" | head -1)
  [ -n "$addr" ] && break
  kill -0 "$server_pid" 2>/dev/null || break
  sleep 0.1
done
if [ -z "$addr" ]; then
  echo "FAIL server did not report its address; stderr:"; cat "$dir/server.err"; exit 1
fi
S=(--server "$addr" --timeout 60)

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 30 --seed 5 --out "$dir/t"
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

kill -TERM "$server_pid"
wait "$server_pid"; rc=$?
server_pid=""
if [ "$rc" -eq 0 ]; then passed=$((passed+1)); else
  failed=$((failed+1)); echo "FAIL sigterm: server exited $rc"; tail -5 "$dir/server.err"
fi

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
