#!/usr/bin/env bash
# `crirl plot` on real outputs (issue 24 item 7): the Taxi map of a real
# solve with Taxi-v3's walls, landmarks and the unvisited legend; a surface
# from a 1D LQG solve with round ticks; curves of two real `crirl eval` runs
# with the expert's return from summary.json and a --reference line;
# --format png|pdf|svg (default from --out's extension) on every
# subcommand, checked by the files' signatures and PNG/PDF sizes; the flag
# errors exit 3 naming the flag.
# Usage: plot_cli_test.sh path/to/crirl
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL -- "$@"

count() { grep -o -- "$2" "$1" 2>/dev/null | wc -l; }
expect() {  # name actual wanted
  if [ "$2" = "$3" ]; then passed=$((passed+1)); else failed=$((failed+1)); echo "FAIL $1: got '$2', want '$3'"; fi
}
magic() { head -c "$2" "$1" 2>/dev/null | od -An -c | tr -d ' \n'; }
# A PNG's width and height (IHDR, big-endian at bytes 16..23).
png_size() { od -An -tu1 -j16 -N8 "$1" | awk '{print $1*16777216+$2*65536+$3*256+$4 "x" $5*16777216+$6*65536+$7*256+$8}'; }
svg_size() { head -c 300 "$1" | sed -n 's/.*<svg[^>]* width="\([0-9.]*\)" height="\([0-9.]*\)".*/\1x\2/p' | head -1; }

"$CRIRL" taxi generate --episodes 40 --eps 0.1 --out "$dir/taxi" >/dev/null
check "solve-taxi" 0 "" -- "$CRIRL" solve --features "$dir/taxi/features.csv" --trajectories "$dir/taxi/trajectories.csv" \
  --num-states 501 --num-actions 6 --absorbing-state 500 --eps 0.1 --quiet --out "$dir/r.json" --table "$dir/r.csv"

# Taxi: walls (6 a panel + the legend's), the four landmarks in each of the
# 20 panels, the unvisited legend; the visited pairs span the scale.
check "taxi-svg" 0 "wrote $dir/taxi.svg" -- "$CRIRL" plot taxi --result "$dir/r.json" --out "$dir/taxi.svg"
expect "taxi-walls" "$(count "$dir/taxi.svg" 'stroke-width="3.5"')" 121
for l in R G Y B; do expect "taxi-landmark-$l" "$(count "$dir/taxi.svg" "paint-order=\"stroke\">$l</text>")" 20; done
expect "taxi-unvisited-legend" "$(count "$dir/taxi.svg" '>state no demonstration visits (not on the colour scale)<')" 1

# --format from the extension, explicit --format over it; PNG at 2x.
check "taxi-png" 0 "wrote" -- "$CRIRL" plot taxi --result "$dir/r.json" --out "$dir/taxi.png"
expect "taxi-png-magic" "$(magic "$dir/taxi.png" 4)" "211PNG"
size=$(svg_size "$dir/taxi.svg"); w=${size%x*}; h=${size#*x}
expect "taxi-png-size" "$(png_size "$dir/taxi.png")" "$((2 * w))x$((2 * h))"
check "taxi-pdf" 0 "wrote" -- "$CRIRL" plot taxi --table "$dir/r.csv" --out "$dir/taxi.pdf"
expect "taxi-pdf-magic" "$(magic "$dir/taxi.pdf" 5)" "%PDF-"
pt_w=$(awk "BEGIN{print $w*0.75}"); pt_h=$(awk "BEGIN{print $h*0.75}")
expect "taxi-pdf-page" "$(grep -ac "/MediaBox \[ 0 0 $pt_w $pt_h \]" "$dir/taxi.pdf")" 1
check "taxi-format-over-ext" 0 "wrote" -- "$CRIRL" plot taxi --table "$dir/r.csv" --format pdf --out "$dir/taxi.fig"
expect "taxi-format-over-ext-magic" "$(magic "$dir/taxi.fig" 4)" "%PDF"
check "taxi-no-ext-svg" 0 "wrote" -- "$CRIRL" plot taxi --table "$dir/r.csv" --out "$dir/taxi_noext"
expect "taxi-no-ext-magic" "$(magic "$dir/taxi_noext" 4)" "<svg"
check "format-unknown" 3 "--format: unknown 'gif' (png, pdf, svg)" -- \
  "$CRIRL" plot taxi --table "$dir/r.csv" --format gif --out "$dir/x.gif"
[ -e "$dir/x.gif" ] && { failed=$((failed+1)); echo "FAIL format-unknown wrote a file"; } || passed=$((passed+1))

# Surface of a 1D LQG solve: round ticks, translucent markers, PNG.
"$CRIRL" lqg generate --out "$dir/lqg" >/dev/null
check "solve-lqg" 0 "" -- "$CRIRL" solve --trajectories "$dir/lqg/trajectories.csv" --quiet --out "$dir/lqg.json"
check "surface-svg" 0 "wrote" -- "$CRIRL" plot surface --model "$dir/lqg.json" --out "$dir/s.svg"
ticks=$(count "$dir/s.svg" 'font-size="10" text-anchor="middle">')
if [ "$ticks" -ge 4 ] && [ "$ticks" -le 8 ]; then passed=$((passed+1)); else failed=$((failed+1)); echo "FAIL surface-x-ticks: $ticks"; fi
expect "surface-markers-translucent" "$(count "$dir/s.svg" 'fill-opacity="0.45"' | awk '{print ($1 > 100)}')" 1
check "surface-png" 0 "wrote" -- "$CRIRL" plot surface --model "$dir/lqg.json" --trajectories "$dir/lqg/trajectories.csv" \
  --trajectories-format csv --format png --out "$dir/s.png"
expect "surface-png-magic" "$(magic "$dir/s.png" 4)" "211PNG"
check "diagnostics-pdf" 0 "wrote" -- "$CRIRL" plot diagnostics --result "$dir/r.json" --out "$dir/d.pdf"
expect "diagnostics-pdf-magic" "$(magic "$dir/d.pdf" 5)" "%PDF-"

# Curves: two real eval runs (the learned reward and the true one), the
# expert's return from summary.json and a --reference line.
"$CRIRL" eval --env taxi --table "$dir/r.csv" --runs 2 --iterations 20 --episodes 10 --eval-every 5 --quiet --out "$dir/crirl"
"$CRIRL" eval --env taxi --true-reward --runs 2 --iterations 20 --episodes 10 --eval-every 5 --quiet --out "$dir/true"
expect "eval-curves-svg-reference" "$(count "$dir/crirl/curves.svg" 'class="reference"')" 3  # expert, optimal, uniform
check "curves" 0 "wrote" -- "$CRIRL" plot curves --curves "$dir/crirl/curves.csv" --curves "$dir/true/curves.csv" \
  --summary "$dir/crirl/summary.json" --summary "$dir/true/summary.json" --reference "target=-50" --out "$dir/c.svg"
expect "curves-lines" "$(count "$dir/c.svg" 'class="line"')" 2
expect "curves-legend-crirl" "$(count "$dir/c.svg" '>crirl</text>')" 1
expect "curves-legend-true" "$(count "$dir/c.svg" '>true</text>')" 1
expect "curves-references" "$(count "$dir/c.svg" 'class="reference"')" 4  # one of each summary's 3, + target
expect "curves-expert" "$(count "$dir/c.svg" '>expert return (')" 1
expect "curves-target" "$(count "$dir/c.svg" '>target (-50)<')" 1
expect "curves-dash" "$(count "$dir/c.svg" 'stroke-dasharray="7,3"')" 2
check "curves-named-metrics-png" 0 "wrote" -- "$CRIRL" plot curves --curves "$dir/crirl/curves.csv" --name CR-IRL \
  --metric return --metric discounted --out "$dir/c.png"
expect "curves-png-magic" "$(magic "$dir/c.png" 4)" "211PNG"
check "curves-bad-reference" 3 '--reference: "expert" is not NAME=VALUE' -- \
  "$CRIRL" plot curves --curves "$dir/crirl/curves.csv" --reference expert --out "$dir/x.svg"
check "curves-name-count" 3 "--name: 1 names for 2 --curves files" -- \
  "$CRIRL" plot curves --curves "$dir/crirl/curves.csv" --curves "$dir/true/curves.csv" --name a --out "$dir/x.svg"
check "curves-metric" 3 "no column nope_mean (metrics: return, discounted, kl)" -- \
  "$CRIRL" plot curves --curves "$dir/crirl/curves.csv" --metric nope --out "$dir/x.svg"
check "curves-summary-not-eval" 3 "not a crirl eval summary.json" -- \
  "$CRIRL" plot curves --curves "$dir/crirl/curves.csv" --summary "$dir/r.json" --out "$dir/x.svg"
check "curves-summary-no-metric" 3 "has no reference for kl (it has: expert_return, optimal_return, uniform_return)" -- \
  "$CRIRL" plot curves --curves "$dir/crirl/curves.csv" --metric kl --summary "$dir/crirl/summary.json" --out "$dir/x.svg"
# An experiment figure CSV (the layout crirl experiment writes: quoted
# labels, here one with a comma): its series, and a --reference line.
printf 'series,x,mean,ci_low,ci_high\n"k*",0,-0.6,-0.6,-0.6\n"k*",300,-0.6,-0.6,-0.6\n"CR-IRL (eco-r, best)",0,-0.2,-0.25,-0.15\n"CR-IRL (eco-r, best)",300,-0.5,-0.55,-0.45\n"true reward",0,-0.2,-0.2,-0.2\n"true reward",300,-0.55,-0.6,-0.5\n' >"$dir/fig.csv"
check "curves-experiment-figure" 0 "wrote" -- "$CRIRL" plot curves --curves "$dir/fig.csv" --reference "k*=-0.6" \
  --x-label "REINFORCE iteration" --y-label k --out "$dir/fig.svg"
expect "figure-lines" "$(count "$dir/fig.svg" 'class="line"')" 3
expect "figure-comma-label" "$(count "$dir/fig.svg" '>CR-IRL (eco-r, best)</text>')" 1
expect "figure-reference" "$(count "$dir/fig.svg" '>k\* (-0.6)</text>')" 1
expect "figure-x-label" "$(count "$dir/fig.svg" '>REINFORCE iteration</text>')" 1
finish
