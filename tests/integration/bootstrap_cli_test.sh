#!/usr/bin/env bash
# Bootstrap intervals (issue 25) end to end: the same data, flags and --seed
# give a byte-identical "bootstrap" block from `crirl solve --out`
# (in-process, on 1, 3 or one thread per core) and `crirl run --out` (a real
# crirl_server, replicates on 2 threads), finite and continuous; `reward eval`
# returns the intervals (on a job and on a continuous result file, the same
# columns as finite); a bad
# level or more replicates than the server's --max-bootstrap-replicates is
# INVALID_ARGUMENT naming the field.
# Usage: bootstrap_cli_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

start_server "$dir/crirl.db" server --max-bootstrap-replicates 6 --bootstrap-threads 2
S=(--server "$addr" --timeout 120)

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 100 --eps 0.1 --seed 5 \
  --out "$dir/t"
DATA=(--trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500 --eps 0.1)
B=(--bootstrap 6 --bootstrap-level 0.8 --seed 11)
check local-solve 0 "bootstrap: 6 replicates" -- "$CRIRL" solve "${DATA[@]}" "${B[@]}" \
  --out "$dir/local.json"
check remote-run 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" "${DATA[@]}" "${B[@]}" --out "$dir/remote.json"
jq -S .bootstrap "$dir/local.json" >"$dir/local.bootstrap"
jq -S .bootstrap "$dir/remote.json" >"$dir/remote.bootstrap"
check finite-block 0 '"replicates": 6' -- cat "$dir/remote.bootstrap"
# crirl solve runs the replicates on --bootstrap-threads (default one per
# core): the block is the same bit for bit on 1 and on 3 threads.
for threads in 1 3; do
  check "local-threads-$threads" 0 "" -- "$CRIRL" solve "${DATA[@]}" "${B[@]}" --quiet \
    --bootstrap-threads "$threads" --out "$dir/threads$threads.json"
  jq -S .bootstrap "$dir/threads$threads.json" >"$dir/threads$threads.bootstrap"
  check "local-threads-$threads-equal" 0 "" -- cmp "$dir/local.bootstrap" \
    "$dir/threads$threads.bootstrap"
done
check bad-threads 2 "--bootstrap-threads" -- "$CRIRL" solve "${DATA[@]}" --bootstrap 4 \
  --bootstrap-threads -1
check finite-remote-equals-local 0 "" -- cmp "$dir/local.bootstrap" "$dir/remote.bootstrap"
check pairs-join-visited 0 "true" -- jq \
  '[.visited_rewards[] | [.state, .action]] == [.bootstrap.pairs[] | [.state, .action]]' \
  "$dir/remote.json"
check other-seed-differs 1 "" -- bash -c "'$CRIRL' solve ${DATA[*]} --bootstrap 6 --seed 12 \
  --bootstrap-level 0.8 --quiet --out '$dir/other.json' && jq -S .bootstrap '$dir/other.json' \
  | cmp -s - '$dir/local.bootstrap'"
job=$(jq -r .job_id "$dir/remote.json")
pair=$(jq -r '.bootstrap.pairs | map(select(.lower != null)) | .[0] | "\(.state),\(.action)"' \
  "$dir/remote.json")
printf 'state,action\n%s\n' "$pair" >"$dir/points.csv"
check reward-eval-interval 0 "lower,upper" -- "$CRIRL" reward eval "${S[@]}" --job "$job" \
  --points "$dir/points.csv"

check bad-level 3 "spec.bootstrap_level" -- "$CRIRL" run "${S[@]}" "${DATA[@]}" --bootstrap 4 \
  --bootstrap-level 1
check bad-level-local 3 "--bootstrap-level (bootstrap.level)" -- "$CRIRL" solve "${DATA[@]}" \
  --bootstrap 4 --bootstrap-level 0
check over-limit 3 "INVALID_ARGUMENT" -- "$CRIRL" run "${S[@]}" "${DATA[@]}" --bootstrap 7
check over-limit-field 3 "--bootstrap (spec.bootstrap_replicates): 7 exceeds the server's limit of 6" -- \
  "$CRIRL" run "${S[@]}" "${DATA[@]}" --bootstrap 7

check lqg-generate 0 "" -- "$CRIRL" lqg generate --dim 1 --episodes 10 --seed 3 --out "$dir/l"
L=(--trajectories "$dir/l/trajectories.csv" --bootstrap 3 --seed 2)
check lqg-local 0 "bootstrap: 3 replicates" -- "$CRIRL" solve "${L[@]}" --out "$dir/llocal.json"
check lqg-remote 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" "${L[@]}" --out "$dir/lremote.json"
jq -S .bootstrap "$dir/llocal.json" >"$dir/llocal.bootstrap"
jq -S .bootstrap "$dir/lremote.json" >"$dir/lremote.bootstrap"
check continuous-block 0 '"support"' -- cat "$dir/lremote.bootstrap"
check continuous-remote-equals-local 0 "" -- cmp "$dir/llocal.bootstrap" "$dir/lremote.bootstrap"
check support-count 0 "true" -- jq '(.bootstrap.support | length) == (.model.values | length)' \
  "$dir/lremote.json"
# `reward eval` on the continuous job and on its result file: the interval
# columns of the finite output (lower,upper), the same bytes both ways; a
# model without intervals (solve --model) keeps the three columns.
ljob=$(jq -r .job_id "$dir/lremote.json")
jq -r '"state_0,action_0",
  "\(.model.support_states[0][0]),\(.model.support_actions[0][0])", "0.25,-0.5"' \
  "$dir/lremote.json" >"$dir/cpoints.csv"
check continuous-eval-remote 0 "" -- "$CRIRL" reward eval "${S[@]}" --job "$ljob" \
  --points "$dir/cpoints.csv" --out "$dir/cremote.csv"
check continuous-eval-columns 0 "state_0,action_0,reward,lower,upper" -- head -1 "$dir/cremote.csv"
check continuous-eval-local 0 "" -- "$CRIRL" reward eval --model "$dir/lremote.json" \
  --points "$dir/cpoints.csv" --out "$dir/clocal.csv"
check continuous-eval-remote-equals-local 0 "" -- cmp "$dir/cremote.csv" "$dir/clocal.csv"
check continuous-eval-bounds 0 "true" -- bash -c "tail -n +2 '$dir/clocal.csv' | \
  awk -F, '{ if (!(\$4 <= \$5)) bad = 1 } END { print (NR == 2 && !bad) ? \"true\" : \"false\" }'"
check lqg-model-only 0 "" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" --seed 2 \
  --model "$dir/lmodel.json" --quiet
check continuous-eval-no-intervals 0 "true" -- bash -c "'$CRIRL' reward eval --model \
  '$dir/lmodel.json' --points '$dir/cpoints.csv' | head -1 | grep -qx 'state_0,action_0,reward' \
  && echo true"

stop_server server
finish
