#!/usr/bin/env bash
# End-to-end tests of the crirl CLI on continuous data: lqg/car generate ->
# solve (continuous trajectories detected from the header) -> reward
# eval-model, and the exit codes and messages on malformed input.
# Usage: continuous_cli_test.sh path/to/crirl
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL -- "$@"

# --- generate -> solve -> eval (10 episodes x 100 steps: ~1 s to solve)
check lqg-generate 0 "K* = [-0.615" -- "$CRIRL" lqg generate --out "$dir/l" --episodes 10 --seed 3
check lqg-header 0 "episode,t,state_0,action_0,reward,done" -- head -1 "$dir/l/trajectories.csv"
check lqg-rows 0 "1001" -- bash -c "wc -l < '$dir/l/trajectories.csv'"
check lqg-expert 0 '"format": "crirl.lqg_expert.v1"' -- cat "$dir/l/expert.json"
check solve 0 "crirl solve: continuous data, 10 episodes, 1000 samples" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --out "$dir/r.json" --model "$dir/m.json"
check result-json 0 '"format": "crirl.continuous_result.v1"' -- cat "$dir/r.json"
check model-json 0 '"format": "crirl.knn_reward_model.v1"' -- cat "$dir/m.json"
check solve-theta-given 0 "theta given" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" \
  --theta "$dir/l/theta.csv" --penalize --sigma 1 --model "$dir/m2.json"
# --- issue 23: --generalize and the held-out diagnostic
check solve-generalize 0 "generalize: reward-basis-scaled, basis 25 features" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --generalize reward-basis-scaled --out "$dir/g.json"
check solve-verdict 0 "verdict: the reward's optimum is" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --generalize scaled-knn
check generalize-json 0 '"method": "reward-basis-scaled"' -- cat "$dir/g.json"
check holdout-json 0 '"verdict":' -- cat "$dir/g.json"
check holdout-off 1 "" -- bash -c "'$CRIRL' solve --trajectories '$dir/l/trajectories.csv' \
  --holdout-folds 0 | grep -q verdict"
check bad-generalize 2 "--generalize" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" \
  --generalize smooth
check scaled-keeps-given-bandwidth 0 '"state_bandwidth": 2.0' -- bash -c "'$CRIRL' solve \
  --trajectories '$dir/l/trajectories.csv' --generalize scaled-knn --state-bandwidth 2 \
  --model '$dir/gm.json' >/dev/null && cat '$dir/gm.json'"
check bad-holdout-folds 3 "--holdout-folds (holdout.folds)" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --holdout-folds 1

printf 'state_0,action_0\n-4,2.5\n-2,1.2\n0,0\n1.5,-1\n3,-2\n' > "$dir/p.csv"
check eval 0 "" -- "$CRIRL" reward eval-model --model "$dir/m.json" --points "$dir/p.csv" \
  --out "$dir/e.csv"
check eval-header 0 "state_0,action_0,reward" -- head -1 "$dir/e.csv"
check eval-rows 0 "6" -- bash -c "wc -l < '$dir/e.csv'"
check eval-points-kept 0 "1.5,-1," -- sed -n 5p "$dir/e.csv"
check eval-finite 0 "ok" -- bash -c "awk -F, 'NR > 1 && \$3 !~ /^-?[0-9.e+-]+\$/ {bad=1} END {print bad ? \"bad\" : \"ok\"}' '$dir/e.csv'"
check eval-stdout 0 "state_0,action_0,reward" -- "$CRIRL" reward eval-model --model "$dir/m.json" \
  --points "$dir/p.csv"
check eval-model-via-reward-eval 0 "" -- bash -c "'$CRIRL' reward eval --model '$dir/m.json' \
  --points '$dir/p.csv' | cmp - '$dir/e.csv'"
check eval-needs-job-or-model 2 "--job J (remote) or --model M" -- "$CRIRL" reward eval --points "$dir/p.csv"
check eval-from-result 0 "" -- bash -c "'$CRIRL' reward eval-model --model '$dir/r.json' \
  --points '$dir/p.csv' | cmp - '$dir/e.csv'"
check penalized-in-unit-interval 0 "ok" -- bash -c "'$CRIRL' reward eval-model --model '$dir/m2.json' \
  --points '$dir/p.csv' | awk -F, 'NR > 1 && (\$3 < 0 || \$3 > 1) {bad=1} END {print bad ? \"bad\" : \"ok\"}'"

check lqg-2d 0 "2D case b" -- "$CRIRL" lqg generate --out "$dir/l2" --dim 2 --case b --episodes 2
check lqg-2d-header 0 "episode,t,state_0,state_1,action_0,action_1,reward,done" -- \
  head -1 "$dir/l2/trajectories.csv"
check car-generate 0 "pass --gamma 0.95" -- "$CRIRL" car generate --out "$dir/c" --episodes 2 --grid 41
check car-solve 0 "state_dim 2, action_dim 1, gamma 0.95" -- "$CRIRL" solve \
  --trajectories "$dir/c/trajectories.csv" --gamma 0.95 --sigma 4
# --- the absorbing state (issue 23): the car data's episodes end with done = 1
check car-solve-absorbing 0 "absorbing state (best): continuing R + -2, entering it R + offset + 0, other terminal R + offset + -38" -- \
  "$CRIRL" solve --trajectories "$dir/c/trajectories.csv" --gamma 0.95 --sigma 4 --penalize \
  --model "$dir/cm.json"
check car-model-terminal 0 '"continuing_offset": -2.0' -- cat "$dir/cm.json"
check car-solve-authors 0 "absorbing state (authors): continuing R + 0, entering it " -- \
  "$CRIRL" solve --trajectories "$dir/c/trajectories.csv" --gamma 0.95 --sigma 4 --penalize \
  --absorbing-rule authors
check car-solve-no-absorbing 1 "0" -- bash -c \
  "'$CRIRL' solve --trajectories '$dir/c/trajectories.csv' --gamma 0.95 --sigma 4 --absorbing-rule none | grep -c 'absorbing state'"
printf 'state_0,state_1,action_0,done\n-0.5,0,4,0\n-0.5,0,4,1\n-0.5,0,4,2\n' > "$dir/cpts.csv"
check eval-done-column 0 "absorbing-continuing 0, other-continuing -38" -- bash -c \
  "'$CRIRL' reward eval-model --model '$dir/cm.json' --points '$dir/cpts.csv' | awk -F, 'NR == 2 { r = \$4 } NR == 3 { b = \$4 } NR == 4 { o = \$4 } END { printf \"absorbing-continuing %.6g, other-continuing %.6g\\n\", b - r, o - r }'"
printf 'state_0,state_1,action_0,done\n-0.5,0,4,7\n' > "$dir/cpts-bad.csv"
check eval-bad-done 3 'cpts-bad.csv:2:4 (done): "7" is not 0, 1 or 2' -- \
  "$CRIRL" reward eval-model --model "$dir/cm.json" --points "$dir/cpts-bad.csv"

# --- bad inputs: exit 3 naming the file position or the field
printf 'episode,t,state_0,action_0\n0,0,1,2\n0,1,x,1\n' > "$dir/bad1.csv"
check bad-number 3 "bad1.csv:3:3 (state_0): \"x\" is not a number" -- "$CRIRL" solve \
  --trajectories "$dir/bad1.csv"
printf 'episode,t,state_0,state_2,action_0\n0,0,1,2,3\n' > "$dir/bad2.csv"
check column-gap 3 "bad2.csv:1:4 (state_2): state_2 without state_1" -- "$CRIRL" solve \
  --trajectories "$dir/bad2.csv"
printf 'episode,t,state_0,action_0,done\n0,0,1,2,1\n0,1,1,2,0\n' > "$dir/bad3.csv"
check done-mid-episode 3 "bad3.csv:2:5 (done)" -- "$CRIRL" solve --trajectories "$dir/bad3.csv"
check bad-gamma 3 "gamma" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" --gamma 1.5
check bad-bandwidth 3 "--state-bandwidth (state_bandwidth)" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --state-bandwidth 0
check bad-sigma-count 3 "--sigma: 2 values" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --sigma 1,2
# --- the Gaussian RBF policy (eq. 5.8): flags and their errors
check car-solve-rbf 0 "Gaussian RBF (eq. 5.8), 36 centres (6 per dimension)" -- "$CRIRL" solve \
  --trajectories "$dir/c/trajectories.csv" --gamma 0.95 --policy rbf --rbf-centres 6 --sigma 0.5 \
  --rbf-bias --bc-ridge 1e-6 --out "$dir/rc.json"
check rbf-singular-fit-names-bc-ridge 3 "--bc-ridge (bc_ridge): the normal equations are singular" -- \
  "$CRIRL" solve --trajectories "$dir/c/trajectories.csv" --gamma 0.95 --policy rbf \
  --rbf-centres 6 --rbf-bias
check car-solve-rbf-json 0 '"model": "gaussian-rbf"' -- cat "$dir/rc.json"
check car-solve-rbf-theta 0 "37" -- bash -c "jq '.theta | length' '$dir/rc.json'"
check rbf-bad-centres 3 "--rbf-centres (rbf.centres_per_dim): 0 must be >= 1" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --policy rbf --rbf-centres 0
check rbf-too-many-centres 3 "--rbf-centres (rbf.centres_per_dim): 100^2 = 10000 centres" -- \
  "$CRIRL" solve --trajectories "$dir/c/trajectories.csv" --gamma 0.95 --policy rbf --rbf-centres 100
check rbf-bad-width 3 "--rbf-width (rbf.width)" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --policy rbf --rbf-width -1
check rbf-flag-without-rbf 3 "apply to --policy rbf only" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --rbf-width 0.5
check rbf-diagonal-gain 3 "--diagonal-gain (gain)" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --policy rbf --diagonal-gain
check rbf-vector-action 3 "--policy (policy): the RBF policy (eq. 5.8) has a scalar action" -- \
  "$CRIRL" solve --trajectories "$dir/l2/trajectories.csv" --policy rbf
check bad-policy 2 "linear" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" --policy quadratic
check max-samples 6 "--max-samples" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" \
  --max-samples 100 --solver dense
check max-samples-reduced-ignores 0 "crirl solve: continuous data" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --max-samples 100
# --- solver paths and the exact SDP criteria (issue 6)
check solve-reduced-json 0 '"solver": "reduced"' -- cat "$dir/r.json"
check solve-projector-json 0 '"num_closed_classes"' -- cat "$dir/r.json"
check solve-dense 0 "crirl solve: continuous data" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --solver dense --out "$dir/rd.json"
check solve-dense-json 0 '"solver": "dense"' -- cat "$dir/rd.json"
check solve-tr-opt 0 "tr-opt" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" \
  --criterion tr-opt --out "$dir/ro.json"
check solve-tr-opt-sdp 0 '"hessian_map_rank": 1' -- cat "$dir/ro.json"
check solve-me-opt-eps 4 "epsilon" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" \
  --criterion me-opt --sdp-epsilon 1e9
check solve-reduced-tr-heu 3 "tr-heu" -- "$CRIRL" solve --trajectories "$dir/l/trajectories.csv" \
  --criterion tr-heu --solver reduced
check solve-bad-solver 3 "unknown solver path" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --solver fast
check finite-flag 3 "--table applies to finite trajectories only" -- "$CRIRL" solve \
  --trajectories "$dir/l/trajectories.csv" --table "$dir/t.csv"
printf 'episode,t,state,action\n0,0,1,2\n' > "$dir/finite.csv"
check continuous-flag 3 "--sigma applies to continuous trajectories only" -- "$CRIRL" solve \
  --trajectories "$dir/finite.csv" --sigma 2
check missing-file 3 "nope.csv" -- "$CRIRL" solve --trajectories "$dir/nope.csv"

sed 's/"state_bandwidth": [0-9.e+-]*/"state_bandwidth": 0/' "$dir/m.json" > "$dir/bad_model.json"
check bad-model 3 "model.kernel.state_bandwidth: must be > 0" -- "$CRIRL" reward eval-model \
  --model "$dir/bad_model.json" --points "$dir/p.csv"
printf '{"format": ' > "$dir/broken.json"
check broken-json 3 "broken.json: not valid JSON" -- "$CRIRL" reward eval-model \
  --model "$dir/broken.json" --points "$dir/p.csv"
check wrong-document 3 "format: expected" -- "$CRIRL" reward eval-model \
  --model "$dir/l/expert.json" --points "$dir/p.csv"
printf 'state_0,state_1,action_0\n1,2,3\n' > "$dir/p2.csv"
check points-dim 3 "p2.csv:1:2 (state_1): the header has 2 state columns, expected state_dim = 1" -- \
  "$CRIRL" reward eval-model --model "$dir/m.json" --points "$dir/p2.csv"
printf 'state_0,action_0\n1,inf\n' > "$dir/p3.csv"
check points-value 3 "p3.csv:2:2 (action_0)" -- "$CRIRL" reward eval-model --model "$dir/m.json" \
  --points "$dir/p3.csv"
check model-missing 3 "nope.json" -- "$CRIRL" reward eval-model --model "$dir/nope.json" \
  --points "$dir/p.csv"

# --- usage errors: exit 2
check usage-eval 2 "--points" -- "$CRIRL" reward eval-model --model "$dir/m.json"
check usage-case 2 "--case applies to --dim 2" -- "$CRIRL" lqg generate --out "$dir/x" --case b
check usage-dim 2 "--dim" -- "$CRIRL" lqg generate --out "$dir/x" --dim 3
check usage-car-eps 2 "--eps" -- "$CRIRL" car generate --out "$dir/x" --eps 2

finish
