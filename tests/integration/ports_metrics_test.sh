#!/usr/bin/env bash
# One server per port, and the Prometheus endpoint: a second crirl_server on
# a port that a first one holds must exit 1 (no SO_REUSEPORT sharing), and
# so must a server whose --metrics_listen port is taken; the first keeps
# serving. /metrics reports RPC counts and latency histograms by method and
# code, uploads (bytes, steps), jobs by state, leases and workers.
# Usage: ports_metrics_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

start_server "$dir/first.db" first --metrics_listen 127.0.0.1:0
maddr=$(sed -n 's/^metrics on //p' "$dir/first.out" | head -1)
check second-on-same-port 1 "cannot listen on $addr" -- \
  "$SERVER" --listen "$addr" --store "$dir/second.db" --workers 1
check second-on-metrics-port 1 "cannot serve metrics on $maddr" -- \
  "$SERVER" --listen 127.0.0.1:0 --store "$dir/third.db" --workers 1 --metrics_listen "$maddr"
check bad-metrics-flag 2 "--metrics-listen" -- \
  "$SERVER" --listen 127.0.0.1:0 --store "$dir/fourth.db" --metrics_listen nonsense

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 100 --seed 5 --out "$dir/t"
check run 0 "SUCCEEDED" -- "$CRIRL" run --server "$addr" --timeout 120 \
  --trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv" \
  --num-states 501 --num-actions 6 --absorbing-state 500 --quiet --table "$dir/r.csv"
check still-serving 0 "SUCCEEDED" -- "$CRIRL" list --server "$addr" --all
check get-missing 3 "NOT_FOUND" -- "$CRIRL" status --server "$addr" --job job-0000000000000000

m() { awk -v k="$1" '$1 == k {print $2}' "$dir/metrics.txt"; }
# The lease thread refreshes the store's job counts every lease_ttl / 3.
for _ in $(seq 1 600); do
  curl -s "http://$maddr/metrics" > "$dir/metrics.txt"
  [ "$(m 'crirl_jobs{state="SUCCEEDED"}')" = "1" ] && break
  sleep 0.1
done
check rpc-counted 0 "1" -- m 'crirl_rpc_requests_total{code="NOT_FOUND",method="GetJob"}'
check rpc-histogram 0 "1" -- m 'crirl_rpc_duration_seconds_count{code="NOT_FOUND",method="GetJob"}'
check submit-counted 0 "1" -- m 'crirl_rpc_requests_total{code="OK",method="SubmitJob"}'
check uploads 0 "1" -- m crirl_uploads_total
check upload-bytes 0 "" -- test "$(m crirl_upload_bytes_total | cut -d. -f1)" -gt 1000
check upload-steps 0 "" -- test "$(m crirl_upload_steps_total | cut -d. -f1)" -gt 100
check jobs-succeeded 0 "1" -- m 'crirl_jobs{state="SUCCEEDED"}'
check queue-depth 0 "0" -- m crirl_queue_depth
check finished 0 "1" -- m 'crirl_jobs_finished_total{state="SUCCEEDED"}'
check claims 0 "1" -- m crirl_lease_claims_total
check phases 0 "" -- grep -q 'crirl_job_phase_duration_seconds_count{phase="eco_q"} 1' "$dir/metrics.txt"
check workers 0 "1" -- m crirl_workers
check utilisation 0 "0" -- m crirl_worker_utilisation
stop_server first

# With --metrics-token-file every scrape needs the token.
printf 'scrape-token-0123456789\n' > "$dir/metrics-token"
chmod 600 "$dir/metrics-token"
start_server "$dir/token.db" token --metrics-listen 127.0.0.1:0 --metrics-token-file "$dir/metrics-token"
maddr=$(sed -n 's/^metrics on //p' "$dir/token.out" | head -1)
check scrape-without-token 0 "401" -- curl -s -o /dev/null -w '%{http_code}' "http://$maddr/metrics"
check scrape-wrong-token 0 "401" -- curl -s -o /dev/null -w '%{http_code}' \
  -H 'Authorization: Bearer scrape-token-0123456788' "http://$maddr/metrics"
check scrape-with-token 0 "crirl_workers 1" -- curl -s \
  -H 'Authorization: Bearer scrape-token-0123456789' "http://$maddr/metrics"
stop_server token
chmod 666 "$dir/metrics-token"
check world-writable-token 1 "writable by every user" -- \
  "$SERVER" --listen 127.0.0.1:0 --store "$dir/w.db" --metrics-listen 127.0.0.1:0 \
  --metrics-token-file "$dir/metrics-token"
check token-needs-listen 2 "--metrics-token-file: needs --metrics-listen" -- \
  "$SERVER" --listen 127.0.0.1:0 --store "$dir/w.db" --metrics-token-file "$dir/metrics-token"
finish
