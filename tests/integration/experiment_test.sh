#!/usr/bin/env bash
# `crirl experiment taxi|lqg|car --quick` end to end: each writes its CSV,
# SVG, report.md and checks.json, and the qualitative claims of thesis
# chapter 5 hold on the written numbers (margins measured on the quick
# variants, seed 1; see the comments).
# Usage: experiment_test.sh path/to/crirl
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL -- "$@"

# value NAME FILE: a named check of checks.json.
value() { jq -r --arg k "$1" '.checks[$k]' "$2"; }
# holds NAME EXPR: awk-evaluated boolean, a passed/failed check.
holds() {
  local name=$1 expr=$2
  if awk "BEGIN { exit !($expr) }"; then passed=$((passed+1)); else
    failed=$((failed+1)); echo "FAIL $name: $expr"; fi
}

check taxi 0 "" -- "$CRIRL" experiment taxi --quick --quiet --out "$dir/taxi"
check taxi-report 0 "Fig. 5.3 (eps = 0.1)" -- cat "$dir/taxi/report.md"
check taxi-svg 0 "</svg>" -- cat "$dir/taxi/fig5_3_eps0.1.svg"
check taxi-csv 0 "series,x,mean,ci_low,ci_high" -- head -1 "$dir/taxi/fig5_3_eps0.csv"
T=$dir/taxi/checks.json
# Measured (quick, seed 1; the thesis's 40 features, standard Adam): uniform
# -394.2; final return after 100 iterations true reward -116.0, CR-IRL -91.7
# (eps 0) / -125.4 (eps 0.1), BC 5.7 / -4.4; KL true 21.4 / 19.2, CR-IRL
# 9.2 / 7.9, BC 0.42 / 0.49. (On the old additive 35 features CR-IRL ended
# at -242 / -282.) Fig. 5.3's speed claim needs the authors' Adam (checked
# below); here we assert what holds with standard Adam: CR-IRL's reward
# teaches (return far above the uniform policy's), its policy is closer to
# the expert than the true reward's (Fig. 5.4), BC imitates best.
u=$(value "fig5_3_eps0.uniform_return" "$T")
for eps in 0 0.1; do
  crf=$(value "fig5_3_eps$eps.CR-IRL.final_return" "$T"); trf=$(value "fig5_3_eps$eps.true reward.final_return" "$T")
  crk=$(value "fig5_4_eps$eps.CR-IRL.final_kl" "$T"); bck=$(value "fig5_4_eps$eps.BC.final_kl" "$T")
  echo "taxi eps $eps: final return CR-IRL $crf true $trf (uniform $u); KL CR-IRL $crk BC $bck"
  holds "taxi-crirl-learns-eps$eps" "$crf > $u + 200"
  holds "taxi-bc-imitates-eps$eps" "$bck < 0.1 * $crk"
done
crk=$(value "fig5_4_eps0.CR-IRL.final_kl" "$T"); trk=$(value "fig5_4_eps0.true reward.final_kl" "$T")
holds "taxi-crirl-kl-below-true-eps0" "$crk < $trk"

# Fig. 5.3's claim on the thesis's 40 features with the authors' Adam (no
# bias correction): CR-IRL's reward teaches faster than the true reward.
# Measured (this command, seed 1): return after 30 iterations CR-IRL -64.5,
# true reward -101.5; docs/results.md (5 data sets x 2 seeds, eps 0.1): after 30
# iterations CR-IRL -63.5, true reward -101.5 (it stalls near -100: it avoids
# the penalties but never delivers); after 100, -10.1 vs -100.7.
check taxi-authors-adam 0 "" -- "$CRIRL" experiment taxi --runs 2 --iterations 30 --eps 0.1 \
  --methods "true reward,CR-IRL" --model-free-only --no-sweep --adam no-bias-correction --quiet \
  --out "$dir/taxi_adam"
A=$dir/taxi_adam/checks.json
cr30=$(value "fig5_3_eps0.1.CR-IRL.return_at30" "$A"); tr30=$(value "fig5_3_eps0.1.true reward.return_at30" "$A")
echo "taxi authors' Adam eps 0.1, return after 30 iterations: CR-IRL $cr30 true $tr30"
holds "taxi-fig5_3-crirl-faster" "$cr30 > $tr30 + 20"

# Resuming (--resume): the same command reuses every learner run kept under
# OUT/runs (the true reward once, CR-IRL per data set) and writes the same
# numbers; a damaged entry is recomputed, not trusted.
cp "$A" "$dir/taxi_adam_first.json"
adam_cmd=("$CRIRL" experiment taxi --runs 2 --iterations 30 --eps 0.1 --methods "true reward,CR-IRL"
  --model-free-only --no-sweep --adam no-bias-correction --resume --out "$dir/taxi_adam")
check taxi-resume 0 "learner runs: 2 reused, 0 computed" -- "${adam_cmd[@]}"
check taxi-resume-identical 0 "" -- cmp "$dir/taxi_adam_first.json" "$A"
check taxi-runs-kept 0 "2" -- sh -c "ls '$dir/taxi_adam/runs' | grep -c '\.json\$'"
victim=$(ls "$dir/taxi_adam/runs"/*.json | head -1)
head -c 100 "$victim" > "$victim.cut" && mv "$victim.cut" "$victim"
check taxi-resume-damaged 0 "learner runs: 1 reused, 1 computed" -- "${adam_cmd[@]}"
check taxi-resume-damaged-identical 0 "" -- cmp "$dir/taxi_adam_first.json" "$A"

check lqg 0 "" -- "$CRIRL" experiment lqg --quick --quiet --out "$dir/lqg"
check lqg-table52 0 "Table 5.2" -- cat "$dir/lqg/report.md"
check lqg-table-thesis 0 "-0.7514 ± 55.45" -- cat "$dir/lqg/table5_2.csv"
L=$dir/lqg/checks.json
# Measured (quick, seed 1): final |k - k*| after 300 iterations, CR-IRL 0.096
# (sigma^2 = 1) and 0.179 (0.01), true reward 0.119 / 0.130; k0 = -0.2 is
# 0.415 away. Table 5.3 (sigma^2 = 0.01): CR-IRL -25021, true -10293
# (thesis -28702 and -6.371). Table 5.2 (sigma^2 = 1): GIRL gradients
# ~1e-15 (thesis ~1e-14). Fig. 5.14 (sigma^2 = 0.01, 1 run): 50NN
# penalised 0.122 vs unpenalised 0.295.
for s in 1 0.01; do
  e=$(value "fig5_11_sigma2_$s.CR-IRL.final_gain_error" "$L")
  e0=$(value "fig5_11_sigma2_$s.true reward.final_gain_error" "$L")
  echo "lqg sigma2 $s: |k-k*| CR-IRL $e true $e0 (k0 = -0.2 is 0.415 away)"
  holds "lqg-crirl-approaches-kstar-$s" "$e < 0.25"
done
h=$(value "table5_3.CR-IRL.sigma0.01" "$L"); ht=$(value "table5_3.true reward.sigma0.01" "$L")
echo "lqg Hessian sigma2 0.01: CR-IRL $h true $ht"
holds "lqg-crirl-hessian-more-negative" "$h < 1.5 * $ht && $ht < 0"
for g in GIRL-square GIRL-abs-val; do
  v=$(value "table5_2.$g.sigma1" "$L")
  holds "lqg-$g-zero-gradient" "$v < 1e-10 && $v > -1e-10"
done
p=$(value "fig5_14_sigma2_0.01.50NN.pen.final_gain_error" "$L")
n=$(value "fig5_14_sigma2_0.01.50NN.nopen.final_gain_error" "$L")
echo "lqg Fig 5.14 sigma2 0.01 50NN: penalised $p unpenalised $n"
holds "lqg-penalty-helps" "$p < $n - 0.05"

check car 0 "" -- "$CRIRL" experiment car --quick --quiet --out "$dir/car"
check car-traj 0 "</svg>" -- cat "$dir/car/fig5_21_eps0.1.svg"
C=$dir/car/checks.json
# Measured (quick, seed 1): FQI on the true reward reaches the DP expert's
# return 0.3972 (= 0.95^18) from s0 at iteration 11 for every eps. With the
# thesis's RBF policy (eq. 5.8, 40 x 40 centres) BC reaches +1 for every eps,
# not optimally (0.3406 / 0.1661 / 0.1748: 22 / 36 / 35 steps), as the
# thesis says. CR-IRL's reward with the default scaled extension teaches FQI
# faster than the true reward (docs/results.md, "Car on the Hill with the
# scaled extension"); measured on the quick variant: CR-IRL first at 0.9 x
# the expert's return at iteration 1 for every eps (true reward 11), both
# runs still there at the last iteration, final 0.387 / 0.397 / 0.387.
for eps in 0 0.1 0.2; do
  t=$(value "fig5_20_eps$eps.true reward.final_return" "$C"); x=$(value "fig5_20_eps$eps.expert_return" "$C")
  r=$(value "fig5_20_eps$eps.CR-IRL.final_return" "$C"); b=$(value "fig5_20_eps$eps.BC.final_return" "$C")
  echo "car eps $eps: true-reward FQI $t expert $x CR-IRL $r BC $b"
  holds "car-true-reward-optimal-eps$eps" "$t > $x - 1e-9"
  holds "car-crirl-in-range-eps$eps" "$r >= -1 && $r <= $x + 1e-9"
  holds "car-bc-suboptimal-eps$eps" "$b < $x"
  holds "car-rbf-bc-reaches-goal-eps$eps" "$(value "fig5_20_eps$eps.BC.reached_goal" "$C") == 1"
  cf=$(value "fig5_20_eps$eps.CR-IRL.first_090" "$C"); tf=$(value "fig5_20_eps$eps.true reward.first_090" "$C")
  holds "car-crirl-no-later-than-true-reward-eps$eps" "$cf <= $tf && $cf <= 15"
  holds "car-crirl-still-there-eps$eps" "$(value "fig5_20_eps$eps.CR-IRL.final_runs_090" "$C") == 1"
done
check car-policy-other-experiment 3 "--policy applies to the car experiment only" -- "$CRIRL" experiment lqg --quick --policy linear --out "$dir/x"
check car-absorbing-other-experiment 3 "--absorbing, --knn and --alpha apply to the car experiment only" -- "$CRIRL" experiment taxi --quick --absorbing best --out "$dir/x"
check car-absorbing-bad-rule 2 "--absorbing" -- "$CRIRL" experiment car --quick --absorbing goal --out "$dir/x"
check car-alpha-other-experiment 3 "--alpha apply to the car experiment only" -- "$CRIRL" experiment lqg --quick --alpha 0.3 --out "$dir/x"
check car-alpha-range 2 "--alpha" -- "$CRIRL" experiment car --quick --alpha 2 --out "$dir/x"
check car-alpha-plain 3 "--alpha weighs the penalised mix; --knn plain has none" -- "$CRIRL" experiment car --quick --knn plain --alpha 0.3 --out "$dir/x"
check car-generalize-bad 3 "--generalize" -- "$CRIRL" experiment car --quick --generalize smooth --out "$dir/x"
finish
