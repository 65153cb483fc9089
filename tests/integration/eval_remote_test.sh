#!/usr/bin/env bash
# crirl-eval on rewards fetched from a real crirl_server by job id: a finite
# Taxi job (`crirl run`) evaluated on taxi, continuous LQG and Car jobs
# (client/examples/continuous_remote) evaluated on lqg and car; plus the
# local-file paths and the documented exit codes.
# Usage: eval_remote_test.sh crirl crirl-eval crirl_server continuous_remote
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL EVAL SERVER CONT -- "$@"
start_server "$dir/crirl.db" server
S=(--server "$addr" --timeout 60)
value() { jq -r "$1" "$2"; }
holds() {
  local name=$1 expr=$2
  if awk "BEGIN { exit !($expr) }"; then passed=$((passed+1)); else
    failed=$((failed+1)); echo "FAIL $name: $expr"; fi
}

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 100 --eps 0.1 --seed 3 --out "$dir/t"
"$CRIRL" run "${S[@]}" --trajectories "$dir/t/trajectories.csv" \
  --features "$dir/t/features.csv" --num-states 501 --num-actions 6 --absorbing-state 500 \
  --eps 0.1 --table "$dir/t/table.csv" >"$dir/run.out" 2>&1
check run 0 "SUCCEEDED" -- cat "$dir/run.out"
fjob=$(sed -n 's/^  job \(.*\) queued$/\1/p' "$dir/run.out")
check taxi-remote 0 "wrote" -- "$EVAL" --env taxi --job "$fjob" "${S[@]}" --runs 2 --iterations 100 \
  --expert-eps 0.1 --out "$dir/et"
check taxi-curves 0 "iteration,return_mean,return_ci_low,return_ci_high" -- head -1 "$dir/et/curves.csv"
u=$(value '.reference.uniform_return' "$dir/et/summary.json")
f=$(value '.metrics.return.final.mean' "$dir/et/summary.json")
echo "taxi remote: uniform $u -> final $f"
# Measured (seeds 1-2, 100 iterations, the thesis's 40 features): -394.2 ->
# -118.8 (-293.6 on the old additive 35 features).
holds taxi-remote-learns "$f > $u + 200"
# The same table from the local file gives the same numbers (same seeds).
check taxi-local 0 "wrote" -- "$EVAL" --env taxi --table "$dir/t/table.csv" --runs 2 --iterations 100 \
  --expert-eps 0.1 --out "$dir/el"
check taxi-local-equals-remote 0 "" -- cmp "$dir/et/curves.csv" "$dir/el/curves.csv"
check taxi-vi 0 "wrote" -- "$EVAL" --env taxi --table "$dir/t/table.csv" --learner value-iteration \
  --iterations 40 --out "$dir/ev"
# The learner on the user's own state features (--features), and the
# authors' Adam without bias correction (--adam no-bias-correction).
check generate-additive 0 "(501 x 35)" -- "$CRIRL" taxi generate --episodes 5 --features additive \
  --out "$dir/ta"
check taxi-own-features 0 "wrote" -- "$EVAL" --env taxi --true-reward --features "$dir/ta/features.csv" \
  --runs 1 --iterations 20 --out "$dir/ef"
nf=$(value '.settings.num_features' "$dir/ef/summary.json")
holds taxi-own-features-used "$nf == 35"
check taxi-std-adam 0 "wrote" -- "$EVAL" --env taxi --true-reward --runs 1 --iterations 20 --out "$dir/es"
check taxi-raw-adam 0 "wrote" -- "$EVAL" --env taxi --true-reward --runs 1 --iterations 20 \
  --adam no-bias-correction --out "$dir/er"
fs=$(value '.metrics.return.final.mean' "$dir/es/summary.json")
fr=$(value '.metrics.return.final.mean' "$dir/er/summary.json")
fo=$(value '.metrics.return.final.mean' "$dir/ef/summary.json")
echo "taxi true reward after 20 it.: 40 features $fs (authors' Adam $fr), additive 35 $fo"
# Larger first steps (about 3.2 x lr) learn more in 20 iterations. Measured
# (seed 1): 40 features -221.7, authors' Adam -103.4, additive 35 -271.1.
holds taxi-raw-adam-faster "$fr > $fs"
check features-not-lqg 3 "--features" -- "$EVAL" --env lqg --true-reward --features "$dir/ta/features.csv" \
  --out "$dir/x"
check features-bad-rows 3 "--features" -- "$EVAL" --env taxi --true-reward --features "$dir/t/trajectories.csv" \
  --out "$dir/x"

"$CONT" "$addr" lqg 20 0.01 1 >"$dir/lqg.out" 2>&1
check lqg-job 0 "SUCCEEDED" -- cat "$dir/lqg.out"
ljob=$(awk '/SUCCEEDED/ {print $2}' "$dir/lqg.out")
check lqg-remote 0 "wrote" -- "$EVAL" --env lqg --job "$ljob" "${S[@]}" --runs 2 --iterations 300 \
  --out "$dir/eq"
k=$(value '.metrics.k.final.mean' "$dir/eq/summary.json")
ks=$(value '.reference.optimal_gain' "$dir/eq/summary.json")
echo "lqg remote: k $k (k* $ks, k0 -0.2)"
# Measured (seeds 1-2, 300 iterations): k = -0.437, |k - k*| = 0.179 (0.415 at k0).
holds lqg-remote-approaches "($k - $ks) < 0.3 && ($ks - $k) < 0.3 && $k < -0.3"

"$CONT" "$addr" car 20 0.1 1 >"$dir/car.out" 2>&1
check car-job 0 "SUCCEEDED" -- cat "$dir/car.out"
cjob=$(awk '/SUCCEEDED/ {print $2}' "$dir/car.out")
check car-remote 0 "wrote" -- "$EVAL" --env car --job "$cjob" "${S[@]}" --runs 1 --iterations 8 \
  --random-episodes 200 --trees 10 --out "$dir/ec"
g=$(value '.greedy_trajectory.reached_goal' "$dir/ec/summary.json")
r=$(value '.metrics.initial_return.final.mean' "$dir/ec/summary.json")
n=$(value '.iterations | length' "$dir/ec/summary.json")
# Our CR-IRL Car reward does not teach FQI to reach the goal (measured:
# reached_goal false; docs/results.md), so only the shape is asserted here;
# the true reward through the same path does reach it.
echo "car remote: reached goal $g, return $r"
holds car-remote-shape "$n == 8 && $r >= -1 && $r <= 1"
check car-true 0 "wrote" -- "$EVAL" --env car --true-reward --runs 1 --iterations 12 \
  --random-episodes 400 --trees 20 --out "$dir/ect"
g=$(value '.greedy_trajectory.reached_goal' "$dir/ect/summary.json")
r=$(value '.metrics.initial_return.final.mean' "$dir/ect/summary.json")
echo "car true reward: reached goal $g, return $r (expert 0.95^18 = 0.3972)"
holds car-true-goal "\"$g\" == \"true\" && $r > 0.39"

# Errors: wrong kind of reward for the environment, unknown job, no server.
check taxi-needs-table 3 "--job" -- "$EVAL" --env taxi --job "$ljob" "${S[@]}" --out "$dir/x"
check lqg-needs-model 3 "--job" -- "$EVAL" --env lqg --job "$fjob" "${S[@]}" --out "$dir/x"
check unknown-job 3 "NOT_FOUND" -- "$EVAL" --env taxi --job nosuchjob "${S[@]}" --out "$dir/x"
check one-input 2 "exactly one" -- "$EVAL" --env taxi --out "$dir/x"
check bad-env 2 "" -- "$EVAL" --env cartpole --true-reward --out "$dir/x"
check bad-table 3 "--table" -- "$EVAL" --env taxi --table "$dir/t/features.csv" --out "$dir/x"
check bad-learner 3 "--learner" -- "$EVAL" --env taxi --true-reward --learner sarsa --out "$dir/x"
check via-crirl 0 "wrote" -- "$CRIRL" eval --env lqg --true-reward --runs 1 --iterations 5 --out "$dir/x"
stop_server server
check unavailable 5 "UNAVAILABLE" -- "$EVAL" --env taxi --job "$fjob" --server 127.0.0.1:1 --timeout 5 --out "$dir/x"
finish
