#!/usr/bin/env bash
# End-to-end tests of the crirl CLI on real files: generate -> solve, and the
# documented exit codes and messages on malformed input.
# Usage: cli_test.sh path/to/crirl
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL -- "$@"

# 50 episodes with eps 0.1: on the thesis's 240 parameters, 20 eps = 0
# episodes leave no ECO-R direction (the policy rank fills |D|).
check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 50 --eps 0.1 --seed 3 --out "$dir/t"
# The thesis's 40 state features per state (6 x 40 = 240 parameters).
check generated-shapes 0 "features.csv (501 x 40), theta.csv (240 values)" -- \
  "$CRIRL" taxi generate --episodes 50 --eps 0.1 --seed 3 --out "$dir/t"
check generate-bad-features 2 "features" -- "$CRIRL" taxi generate --features onehot --out "$dir/x"
check generated-files 0 "episode,t,state,action,reward,done" -- head -1 "$dir/t/trajectories.csv"
check solve 0 "ECO-Q: policy rank" -- "$CRIRL" solve --trajectories "$dir/t/trajectories.csv" \
  --features "$dir/t/features.csv" --num-states 501 --num-actions 6 --absorbing-state 500 \
  --out "$dir/r.json" --table "$dir/r.csv"
check result-json 0 '"format": "crirl.finite_result.v1"' -- cat "$dir/r.json"
check table-rows 0 "502" -- bash -c "wc -l < '$dir/r.csv'"
check theta-given 0 "theta given" -- "$CRIRL" solve --trajectories "$dir/t/trajectories.csv" \
  --features "$dir/t/features.csv" --theta "$dir/t/theta.csv" --num-states 501 --num-actions 6
check tr-heu-or-diagnostic-eps0 4 "use criterion tr-proj" -- "$CRIRL" solve \
  --trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv" --criterion tr-heu \
  --definiteness-ratio 0 --num-states 501 --num-actions 6

printf 'episode,t,state,action\n0,0,1,2\n0,1,x,1\n' > "$dir/bad1.csv"
check bad-int 3 "bad1.csv:3:3 (state)" -- "$CRIRL" solve --trajectories "$dir/bad1.csv"
printf 'episode,t,state,action\n0,0,1,2\n0,2,1,1\n' > "$dir/bad2.csv"
check t-gap 3 "bad2.csv:3" -- "$CRIRL" solve --trajectories "$dir/bad2.csv"
printf 'episode,t,state,action\n0,0,9,2\n' > "$dir/bad3.csv"
check state-range 3 "state" -- "$CRIRL" solve --trajectories "$dir/bad3.csv" --num-states 5
check missing-file 3 "nope.csv" -- "$CRIRL" solve --trajectories "$dir/nope.csv"
check bad-gamma 3 "gamma" -- "$CRIRL" solve --trajectories "$dir/t/trajectories.csv" --gamma 1.5
check bad-criterion 3 "criterion" -- "$CRIRL" solve --trajectories "$dir/t/trajectories.csv" --criterion nope
printf '1\n2\n' > "$dir/theta.csv"
check theta-size 3 "--theta (theta): size 2" -- "$CRIRL" solve --trajectories "$dir/t/trajectories.csv" \
  --features "$dir/t/features.csv" --theta "$dir/theta.csv"
check table-needs-sizes 3 "--table needs" -- "$CRIRL" solve --trajectories "$dir/t/trajectories.csv" \
  --features "$dir/t/features.csv" --table "$dir/x.csv"
check usage 2 "trajectories" -- "$CRIRL" solve
check usage-sub 2 "" -- "$CRIRL"

finish
