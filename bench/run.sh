#!/usr/bin/env bash
# The issue-13 performance table (docs/benchmarks.md): each row's Google
# Benchmark in its own process (so the peak RSS is that row's), the new code
# and, when built with -DCRIRL_BASELINE_CORE=<old libcrirl_core.a>, the
# baseline (*_before binaries) in the same run, plus the log-log scaling
# exponents (least squares of log time on log size).
# Usage: bash bench/run.sh [build-dir]
#   (ends with the upload row, bench/upload_throughput.sh; UPLOAD=0 skips it)
#   FULL=1 adds the 1e7-sample LQG row (about a minute and a few GiB).
set -euo pipefail
BUILD="${1:-build}"
B="$BUILD/bench"
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT

# run <binary> <filter> <label>: one benchmark, JSON into $OUT/<label>.json
run() {
  local bin="$1" filter="$2" label="$3"
  [ -x "$bin" ] || return 0
  nice -n 10 "$bin" --benchmark_filter="$filter" --benchmark_format=json \
    >"$OUT/$label.json" 2>/dev/null || echo "{\"failed\": \"$label\"}" >"$OUT/$label.json"
}

finite_sizes="10 100 1000 5000 20000"
continuous_sizes="100 300 1000 3000 10000"
[ "${FULL:-0}" = 1 ] && continuous_sizes="$continuous_sizes 100000"
for v in after before; do
  suffix=""; [ "$v" = before ] && suffix="_before"
  for n in $finite_sizes; do
    run "$B/finite_scaling_bench$suffix" "BM_SolveFiniteTaxi/$n/" "finite_${v}_$n"
  done
  run "$B/finite_scaling_bench$suffix" "BM_SolveFiniteTaxiHeuristic/100/" "heu_${v}_100"
  for n in $continuous_sizes; do
    # The baseline refuses 1e7 samples (max_reduced_samples) and needs > 10 GiB.
    [ "$v" = before ] && [ "$n" = 100000 ] && continue
    run "$B/continuous_scaling_bench$suffix" "BM_SolveContinuousLqg/$n/" "cont_${v}_$n"
  done
done

python3 - "$OUT" <<'EOF'
import json, math, os, sys
out = sys.argv[1]

def load(label):
    path = os.path.join(out, label + ".json")
    if not os.path.exists(path):
        return None
    d = json.load(open(path))
    if "benchmarks" not in d or not d["benchmarks"]:
        return None
    b = d["benchmarks"][0]
    if b.get("error_occurred"):
        return None
    return b

def slope(points):
    pts = [(math.log(n), math.log(t)) for n, t in points if t and t > 0]
    if len(pts) < 2:
        return float("nan")
    mx = sum(x for x, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    return sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)

def row(kind, size_key, sizes, phases):
    print(f"\n{kind}")
    print(f"| size | version | wall s | CPU s | peak RSS MiB | " + " | ".join(phases) + " |")
    print("|---|---|---|---|---|" + "---|" * len(phases))
    fits = {}
    for v in ("before", "after"):
        pts = []
        for n in sizes:
            b = load(f"{kind}_{v}_{n}")
            if b is None:
                continue
            sec = b["real_time"] / 1000.0  # kMillisecond
            cpu = b["cpu_time"] / 1000.0  # main thread, per iteration
            size = b.get(size_key, n)
            pts.append((size, sec))
            ph = " | ".join(f"{b.get(p + '_s', float('nan')):.3f}" for p in phases)
            print(f"| {size:.0f} | {v} | {sec:.3f} | {cpu:.3f} | {b.get('peak_rss_MiB', float('nan')):.0f} | {ph} |")
        fits[v] = (slope(pts), pts)
    # Exponents on wall time (phases are wall-clock too).
    for v, (s, pts) in fits.items():
        if pts:
            print(f"scaling exponent ({v}, {pts[0][0]:.0f}..{pts[-1][0]:.0f}): {s:.2f}")

row("finite", "steps", [10, 100, 1000, 5000, 20000],
    ["bc", "occupancy", "eco_q", "eco_r", "hessian", "select", "diagnostics"])
row("heu", "eco_r_dim", [100], ["eco_q", "eco_r", "hessian", "select", "diagnostics"])
row("cont", "samples", [100, 300, 1000, 3000, 10000, 100000],
    ["eco_q", "eco_r", "hessian", "select", "diagnostics", "extension"])
EOF

# The upload row (docs/benchmarks.md, "Upload"): `crirl upload` to a real
# crirl_server on 127.0.0.1:0 (bench/upload_throughput.sh; BEFORE_CRIRL /
# BEFORE_SERVER add the baseline's binaries). UPLOAD=0 skips it.
if [ "${UPLOAD:-1}" = 1 ] && [ -x "$BUILD/client/crirl" ] && [ -x "$BUILD/server/crirl_server" ]; then
  echo
  echo "upload"
  bash "$(dirname "$0")/upload_throughput.sh" "$BUILD/client/crirl" "$BUILD/server/crirl_server" \
    "${UPLOAD_RUNS:-3}"
fi
