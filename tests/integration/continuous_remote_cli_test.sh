#!/usr/bin/env bash
# Continuous data through the remote CLI against a real crirl_server:
# upload / run / submit with the continuous options of `crirl solve`,
# `result --model` equal (byte for byte) to `crirl solve --model` on the same
# input (linear and RBF policies), `reward eval --job` equal to `reward eval-model` on that model,
# --json / header lines, `datasets list|show|delete`, `jobs delete`.
# Usage: continuous_remote_cli_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

"$CRIRL" lqg generate --out "$dir/l" --episodes 5 --seed 4 >/dev/null
T=$dir/l/trajectories.csv
OPTS=(--sigma 0.5 --neighbors 3 --state-bandwidth 2 --penalize --alpha 0.4)
check solve-local 0 "" -- "$CRIRL" solve --trajectories "$T" "${OPTS[@]}" --model "$dir/local.json" --quiet
"$CRIRL" convert --quiet "$T" "$dir/l.h5"

start_server "$dir/crirl.db" server
S=(--server "$addr" --timeout 120)
check run 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" --trajectories "$T" "${OPTS[@]}" --model "$dir/remote.json" --quiet
check same-model-as-solve 0 "" -- cmp "$dir/local.json" "$dir/remote.json"
# alpha 0 (the reward is the penalty alone) means 0 both ways: the wire spec
# carries it with field presence instead of reading 0 as "default 0.5".
A0=(--sigma 0.5 --neighbors 3 --penalize --alpha 0)
check solve-alpha-0 0 "penalty alpha 0," -- "$CRIRL" solve --trajectories "$T" "${A0[@]}" --model "$dir/local_a0.json"
check run-alpha-0 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" --trajectories "$T" "${A0[@]}" --model "$dir/remote_a0.json" --quiet
check same-alpha-0-model-as-solve 0 "" -- cmp "$dir/local_a0.json" "$dir/remote_a0.json"
check solve-alpha-default 0 "penalty alpha 0.5," -- "$CRIRL" solve --trajectories "$T" "${A0[@]:0:5}" --model "$dir/local_a05.json"
check alpha-0-is-not-the-default 1 "" -- cmp -s "$dir/local_a05.json" "$dir/local_a0.json"

# The Gaussian RBF policy (eq. 5.8) end to end: `run --policy rbf` stores the
# same reward model (byte for byte) and theta as in-process `solve --policy
# rbf`, and it is not the linear policy's reward.
RBF=(--policy rbf --rbf-centres 6 --rbf-width 0.3 --sigma 0.5 --neighbors 3)
check solve-local-rbf 0 "Gaussian RBF (eq. 5.8), 6 centres" -- "$CRIRL" solve --trajectories "$T" "${RBF[@]}" --model "$dir/local_rbf.json" --out "$dir/local_rbf_result.json"
check run-rbf 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" --trajectories "$T" "${RBF[@]}" --model "$dir/remote_rbf.json" --out "$dir/remote_rbf_result.json" --quiet
check same-rbf-model-as-solve 0 "" -- cmp "$dir/local_rbf.json" "$dir/remote_rbf.json"
check rbf-differs-from-linear 1 "" -- cmp -s "$dir/local.json" "$dir/local_rbf.json"
same_theta() {  # local and remote result JSON: same policy, theta and rewards
  python3 - "$1" "$2" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
pa, pb = a["summary"]["policy"], b["summary"]["policy"]
assert pa["model"] == pb["model"] == "gaussian-rbf", (pa, pb)
assert pa["rbf"] == pb["rbf"] and pa["rbf"]["num_centres"] == 6 and pa["rbf"]["width"] == 0.3, (pa, pb)
assert len(a["theta"]) == 6 and a["theta"] == b["theta"], (a["theta"], b["theta"])
assert a["model"]["values"] == b["model"]["values"]
print("same theta", a["theta"])
PY
}
check same-rbf-theta-as-solve 0 "same theta" -- same_theta "$dir/local_rbf_result.json" "$dir/remote_rbf_result.json"

# upload from HDF5 (same content, same id), submit, watch, result --model.
check upload-h5 0 "already stored" -- "$CRIRL" upload "${S[@]}" --trajectories "$dir/l.h5"
dataset=$("$CRIRL" upload "${S[@]}" --trajectories "$dir/l.h5" --quiet)
job=$("$CRIRL" submit "${S[@]}" --dataset "$dataset" "${OPTS[@]}" 2>&1)
check watch 0 "SUCCEEDED" -- "$CRIRL" watch "${S[@]}" --job "$job"
check result-model 0 "" -- "$CRIRL" result "${S[@]}" --job "$job" --out "$dir/r.json" --model "$dir/submit.json"
check same-model-submit 0 "" -- cmp "$dir/local.json" "$dir/submit.json"
# The held-out diagnostic (issue 23) through Diagnostics.holdout: `run`
# prints the lines `solve` prints, with the same numbers.
"$CRIRL" run "${S[@]}" --trajectories "$T" "${OPTS[@]}" --quiet > "$dir/run_out.txt"
check run-heldout 0 "  held-out (2 folds): gradient [" -- cat "$dir/run_out.txt"
check run-verdict 0 "  verdict: the reward's optimum is" -- cat "$dir/run_out.txt"
check run-same-heldout-as-solve 0 "$(grep '  held-out (2 folds)' "$dir/run_out.txt")" -- "$CRIRL" solve --trajectories "$T" "${OPTS[@]}"
check finite-flag-refused 3 "--eps applies to finite datasets only" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --eps 0.1
check bad-alpha-names-flag 3 "--alpha (spec.knn.alpha): 2 is outside [0, 1]" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --alpha 2
check bad-rbf-centres-names-flag 3 "--rbf-centres (spec.gaussian_rbf.centres_per_dim): -1 must be >= 1" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --policy rbf --rbf-centres -1
check bad-rbf-width-names-flag 3 "--rbf-width (spec.gaussian_rbf.width)" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --policy rbf --rbf-width -2
check rbf-flag-needs-rbf-policy 3 "apply to --policy rbf only" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --rbf-centres 3
check bad-sigma-names-flag 3 "--sigma (spec.gaussian_linear.sigma)[0]" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --sigma -1
# The in-process-only options are JobSpec fields now; the server bounds the
# two its memory estimate assumes (a lower value is fine, as in process).
check max-samples-above-server-limit 6 "--max-samples (spec.max_samples): 7000 is above this server's limit 6000" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --max-samples 7000
check max-samples-remote 6 "exceed the dense solver's limit max_samples = 100" -- "$CRIRL" run "${S[@]}" --trajectories "$T" --max-samples 100 --solver dense --quiet
check value-options-remote 0 "SUCCEEDED" -- "$CRIRL" run "${S[@]}" --trajectories "$T" --value-neighbors 4 --value-bandwidth-rule adaptive --value-estimator authors --quiet
check occupancy-on-continuous 3 "--occupancy applies to finite datasets only" -- "$CRIRL" submit "${S[@]}" --dataset "$dataset" --occupancy monte-carlo
check table-of-continuous 4 "no reward table" -- "$CRIRL" result "${S[@]}" --job "$job" --table "$dir/t.csv"

printf 'state_0,action_0\n-4,2.5\n-2,1.2\n0,0\n1.5,-1\n3,-2\n' > "$dir/p.csv"
"$CRIRL" reward eval-model --model "$dir/local.json" --points "$dir/p.csv" --out "$dir/e_local.csv"
check reward-eval-job 0 "" -- "$CRIRL" reward eval "${S[@]}" --job "$job" --points "$dir/p.csv" --out "$dir/e_remote.csv"
check same-eval 0 "" -- cmp "$dir/e_local.csv" "$dir/e_remote.csv"

# A done column (issue 23) goes as query_ends: on a Car on the Hill job (its
# episodes end in the absorbing state) `reward eval --job` equals
# `reward eval-model` on the same model, terminal rewards included.
"$CRIRL" car generate --out "$dir/c" --episodes 2 --grid 41 >/dev/null
CAR=(--gamma 0.95 --sigma 4 --penalize)
"$CRIRL" solve --trajectories "$dir/c/trajectories.csv" "${CAR[@]}" --model "$dir/car_local.json" --quiet
car_dataset=$("$CRIRL" upload "${S[@]}" --trajectories "$dir/c/trajectories.csv" --gamma 0.95 --quiet)
car_job=$("$CRIRL" submit "${S[@]}" --dataset "$car_dataset" "${CAR[@]:2}" 2>&1)
check watch-car 0 "SUCCEEDED" -- "$CRIRL" watch "${S[@]}" --job "$car_job"
check result-car-model 0 "" -- "$CRIRL" result "${S[@]}" --job "$car_job" --model "$dir/car_remote.json"
check same-car-model-as-solve 0 "" -- cmp "$dir/car_local.json" "$dir/car_remote.json"
printf 'state_0,state_1,action_0,done\n-0.5,0,4,0\n-0.5,0,4,1\n-0.5,0,4,2\n0.3,1,-4,1\n' > "$dir/cpts.csv"
printf 'state_0,state_1,action_0\n-0.5,0,4\n-0.5,0,4\n-0.5,0,4\n0.3,1,-4\n' > "$dir/cpts-nodone.csv"
"$CRIRL" reward eval-model --model "$dir/car_local.json" --points "$dir/cpts.csv" --out "$dir/ce_local.csv"
check reward-eval-job-done 0 "" -- "$CRIRL" reward eval "${S[@]}" --job "$car_job" --points "$dir/cpts.csv" --out "$dir/ce_remote.csv"
check same-eval-done 0 "" -- cmp "$dir/ce_local.csv" "$dir/ce_remote.csv"
"$CRIRL" reward eval "${S[@]}" --job "$car_job" --points "$dir/cpts-nodone.csv" --out "$dir/ce_nodone.csv"
check done-column-matters 1 "" -- cmp -s "$dir/ce_remote.csv" "$dir/ce_nodone.csv"
printf 'state_0,state_1,action_0,done\n-0.5,0,4,7\n' > "$dir/cpts-bad.csv"
check reward-eval-job-bad-done 3 'cpts-bad.csv:2:4 (done): "7" is not 0, 1 or 2' -- "$CRIRL" reward eval "${S[@]}" --job "$car_job" --points "$dir/cpts-bad.csv"
"$CRIRL" jobs delete "${S[@]}" "$car_job" >/dev/null
"$CRIRL" datasets delete "${S[@]}" "$car_dataset" >/dev/null

# Store management and output for scripts.
check datasets-list-header 0 "DATASET" -- "$CRIRL" datasets list "${S[@]}"
check datasets-list 0 "$dataset" -- "$CRIRL" datasets list "${S[@]}"
check datasets-list-json 0 "\"dataset_id\": \"$dataset\"" -- "$CRIRL" datasets list "${S[@]}" --json
check datasets-show 0 "domain: continuous 1+1" -- "$CRIRL" datasets show "${S[@]}" "$dataset"
check status-json 0 "\"state\": \"JOB_STATE_SUCCEEDED\"" -- "$CRIRL" status "${S[@]}" --job "$job" --json
check list-header 0 "JOB	STATE	PHASE" -- "$CRIRL" list "${S[@]}"
check list-json 0 "\"job_id\": \"$job\"" -- "$CRIRL" list "${S[@]}" --json --all
check jobs-delete 0 "deleted job $job" -- "$CRIRL" jobs delete "${S[@]}" "$job"
check jobs-delete-again 3 "NOT_FOUND" -- "$CRIRL" jobs delete "${S[@]}" "$job"
other=$("$CRIRL" list "${S[@]}" --json --all | grep -o '"job_id": "[^"]*"' | head -1 | cut -d'"' -f4)
[ -n "$other" ] && "$CRIRL" jobs delete "${S[@]}" "$other" >/dev/null
check datasets-delete 0 "deleted dataset $dataset" -- "$CRIRL" datasets delete "${S[@]}" "$dataset"
check datasets-show-deleted 3 "NOT_FOUND" -- "$CRIRL" datasets show "${S[@]}" "$dataset"
stop_server server
finish
