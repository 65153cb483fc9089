#!/usr/bin/env bash
# Replicas on one PostgreSQL (real processes, real database):
#  1. kill -9: two crirl_server replicas (one worker each, 2 s leases) share
#     a fresh database; 20 Taxi tr-heu jobs (4 specs x 5) are submitted to both;
#     replica A is killed with SIGKILL while it runs a job. Replica B must
#     take over: 20/20 SUCCEEDED, each result table byte-identical to the
#     uninterrupted in-process `crirl solve` of its spec, each job with
#     exactly one SUCCEEDED event, after its last "started" event, and
#     attempts = number of "started" events (2 for the job A was running).
#  2. partition: replica B claims a slow job and is frozen (SIGSTOP) past its
#     lease; a new replica C re-queues the job, runs it to SUCCEEDED; B is
#     resumed (SIGCONT): it must abandon its run without writing (its
#     crirl_leases_lost_total becomes 1), and the job keeps C's result, one
#     SUCCEEDED event, attempts 2.
# Usage: replicas_test.sh crirl crirl_server postgres.sh PG_STATE_DIR
# Exits 77 (CTest: skipped) when the fixture has no PostgreSQL.
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER PG PG_STATE -- "$@"

if [ -f "$PG_STATE/skipped" ]; then
  echo "SKIPPED: no PostgreSQL for the tests: $(cat "$PG_STATE/skipped")"; exit 77
fi
if [ ! -f "$PG_STATE/dsn" ]; then
  echo "FAIL: $PG_STATE/dsn missing (run through ctest: fixture postgres)"; exit 1
fi
DSN=$(bash "$PG" createdb "$PG_STATE" "replicas_$$") || { echo "FAIL createdb"; exit 1; }
PSQL=(/usr/lib/postgresql/15/bin/psql -qtA "$DSN")

declare -A pid addr metrics
cleanup_replicas() {
  for r in "${!pid[@]}"; do
    kill -CONT "${pid[$r]}" 2>/dev/null; kill -KILL "${pid[$r]}" 2>/dev/null
  done
}
trap 'cleanup_replicas; cleanup' EXIT

# start_replica NAME: crirl_server on the shared database, port 0, metrics on port 0.
start_replica() {
  local r=$1
  "$SERVER" --listen 127.0.0.1:0 --store "$DSN" --workers 1 --lease_seconds 2 \
    --metrics_listen 127.0.0.1:0 >"$dir/$r.out" 2>"$dir/$r.err" &
  pid[$r]=$!
  addr[$r]=""
  for _ in $(seq 1 300); do
    addr[$r]=$(sed -n 's/^listening on //p' "$dir/$r.out" | head -1)
    [ -n "${addr[$r]}" ] && break
    kill -0 "${pid[$r]}" 2>/dev/null || break
    sleep 0.1
  done
  metrics[$r]=$(sed -n 's/^metrics on //p' "$dir/$r.out" | head -1)
  if [ -z "${addr[$r]}" ]; then
    echo "FAIL replica $r did not start; stderr:"; cat "$dir/$r.err"
    echo "$passed passed, $((failed+1)) failed"; exit 1
  fi
}

# metric NAME REPLICA: the value of an unlabelled metric on a replica's /metrics.
metric() {
  curl -s "http://${metrics[$2]}/metrics" | awk -v m="$1" '$1 == m {print $2}'
}

# events_ok JOB SERVER: exactly one SUCCEEDED event, after the last "started",
# and attempts == number of "started" events. Prints "ok STARTS" or why not.
events_ok() {
  local log; log=$("$CRIRL" watch --server "$2" --timeout 60 --job "$1" 2>&1)
  local starts; starts=$(grep -c '^[0-9]* RUNNING - 0.000 started$' <<<"$log")
  local succ; succ=$(grep -c '^[0-9]* SUCCEEDED ' <<<"$log")
  local last_start; last_start=$(grep -n '^[0-9]* RUNNING - 0.000 started$' <<<"$log" | tail -1 | cut -d: -f1)
  local succ_line; succ_line=$(grep -n '^[0-9]* SUCCEEDED ' <<<"$log" | tail -1 | cut -d: -f1)
  local attempts; attempts=$("$CRIRL" status --server "$2" --job "$1" | sed -n 's/^  attempts: //p')
  if [ "$succ" -eq 1 ] && [ -n "$last_start" ] && [ "$succ_line" -gt "$last_start" ] &&
     [ "$attempts" = "$starts" ]; then
    echo "ok $starts"
  else
    echo "bad: $succ SUCCEEDED events, $starts starts, attempts '$attempts'"; echo "$log" | tail -5
  fi
}

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 4000 --seed 11 --out "$dir/t"
DATA=(--trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500)
# tr-heu jobs on 4000 expert episodes (about 2.4 s each here) so that a job
# outlasts its submission (about 80 ms) and the queue stays deep while the
# test looks for one that A runs: with tr-proj jobs (about 50 ms on the 40
# features), and with tr-heu on 100 episodes since its Lanczos path (0.2 s),
# the jobs finished before A was seen running one.
HEU=(--criterion tr-heu --definiteness-ratio 0.5)
SPECS=("--eps 0" "--eps 0.05" "--eps 0.1" "--eps 0.2")

# --- 1. kill -9 one of two replicas during 20 jobs.
# A starts first and takes the even jobs, so that it is sure to be running one
# when it is killed even on a loaded machine (with both replicas racing from
# the start, a starved A could see B claim every job); B then joins, takes the
# odd jobs and shares the queue.
start_replica a
check metrics-served 0 "crirl_workers 1" -- curl -s "http://${metrics[a]}/metrics"
dataset=$("$CRIRL" upload --server "${addr[a]}" "${DATA[@]}" --quiet)
jobs=(); job_spec=()
submit_job() {  # submit_job INDEX REPLICA
  local k=$(($1 % 4))
  # shellcheck disable=SC2086
  jobs[$1]=$("$CRIRL" submit --server "${addr[$2]}" --dataset "$dataset" "${HEU[@]}" ${SPECS[$k]})
  job_spec[$1]=$k
}
for i in $(seq 0 2 18); do submit_job "$i" a; done
start_replica b
for i in $(seq 1 2 19); do submit_job "$i" b; done
if [ "${#jobs[@]}" -ne 20 ] || [ -z "${jobs[19]}" ]; then
  echo "FAIL submit: ${jobs[*]}"; echo "$passed passed, $((failed+1)) failed"; exit 1
fi
# Kill A while it runs a job (its lease rows name it host:pid), after some
# jobs have finished so that the kill falls mid-run, not at the start.
victim=""; done_jobs=0
deadline=$((SECONDS + 240))
while [ $SECONDS -lt $deadline ]; do
  row=$("${PSQL[@]}" -c "SELECT (SELECT count(*) FROM jobs WHERE state = 3) || ' ' ||
    coalesce((SELECT id FROM jobs WHERE state = 2 AND lease_owner LIKE '%:${pid[a]}' LIMIT 1), '')")
  done_jobs=${row%% *}; victim=${row#* }; [ "$victim" = "$row" ] && victim=""
  [ -n "$victim" ] && [ "$done_jobs" -ge 2 ] && break
  victim=""; sleep 0.05
done
echo "kill -9 of replica a (pid ${pid[a]}) while it runs $victim, $done_jobs of 20 jobs finished"
if [ -z "$victim" ]; then
  echo "replica a's claims: $(metric crirl_lease_claims_total a); log:"; tail -20 "$dir/a.err"
  "${PSQL[@]}" -c "SELECT id, state, lease_owner, attempts FROM jobs ORDER BY id" | head -25
fi
kill -KILL "${pid[a]}"; wait "${pid[a]}" 2>/dev/null; unset 'pid[a]'
if [ -n "$victim" ]; then passed=$((passed+1)); else
  failed=$((failed+1)); echo "FAIL kill-mid-job: replica a never ran a job"
fi
ok=0; twice=0
for i in "${!jobs[@]}"; do
  j=${jobs[$i]}
  check "watch-$i" 0 "SUCCEEDED" -- "$CRIRL" watch --server "${addr[b]}" --timeout 300 --job "$j"
  "$CRIRL" result --server "${addr[b]}" --job "$j" --table "$dir/$j.csv" >/dev/null 2>&1
  verdict=$(events_ok "$j" "${addr[b]}")
  case "$verdict" in
    "ok 1") ok=$((ok+1)) ;;
    "ok 2") ok=$((ok+1)); twice=$((twice+1)) ;;
    *) echo "FAIL events of $j: $verdict" ;;
  esac
done
check all-succeeded 0 "" -- test "$("$CRIRL" list --server "${addr[b]}" --state succeeded --all | tail -n +2 | wc -l)" -eq 20
check exactly-once 0 "" -- test "$ok" -eq 20
check victim-rerun 0 "attempts: 2" -- "$CRIRL" status --server "${addr[b]}" --job "$victim"
check victim-requeued 0 "re-queued after a restart or a lost replica" -- \
  "$CRIRL" watch --server "${addr[b]}" --job "$victim"
# Only jobs A was running were re-run (one worker: exactly the victim).
check one-rerun 0 "" -- test "$twice" -eq 1
for k in 0 1 2 3; do
  # shellcheck disable=SC2086
  check "solve-$k" 0 "ECO-Q" -- "$CRIRL" solve "${DATA[@]}" "${HEU[@]}" ${SPECS[$k]} --table "$dir/ref$k.csv"
done
same=0
for i in "${!jobs[@]}"; do
  cmp -s "$dir/${jobs[$i]}.csv" "$dir/ref${job_spec[$i]}.csv" && same=$((same+1))
done
check results-identical 0 "" -- test "$same" -eq 20
check claims-metric 0 "" -- test "$(metric crirl_lease_claims_total b)" -ge 2  # at least the re-run of the victim and one job of its own

# --- 2. partition: B frozen past its lease while running; C takes over.
SLOW=(--criterion tr-heu --definiteness-ratio 0.5)
# B must be frozen while it still runs the job: if the job finished between
# the poll and SIGSTOP (a few ms of a 2 s job), resume B and try a new job.
running=0
for _try in 1 2 3; do
  slow=$("$CRIRL" submit --server "${addr[b]}" --dataset "$dataset" "${SLOW[@]}")
  for _ in $(seq 1 600); do
    [ "$("${PSQL[@]}" -c "SELECT lease_owner FROM jobs WHERE id = '$slow' AND state = 2")" != "" ] &&
      { running=1; break; }
    sleep 0.05
  done
  kill -STOP "${pid[b]}"
  [ "$running" -eq 1 ] &&
    [ "$("${PSQL[@]}" -c "SELECT state FROM jobs WHERE id = '$slow'")" = "2" ] && break
  echo "job $slow was not running when B was frozen; retrying"
  running=0; kill -CONT "${pid[b]}"
done
start_replica c
check takeover 0 "SUCCEEDED" -- "$CRIRL" watch --server "${addr[c]}" --timeout 300 --job "$slow"
"$CRIRL" result --server "${addr[c]}" --job "$slow" --table "$dir/slow-c.csv" >/dev/null 2>&1
kill -CONT "${pid[b]}"
lost=""
for _ in $(seq 1 600); do
  lost=$(metric crirl_leases_lost_total b)
  [ "$lost" = "1" ] && break
  sleep 0.1
done
check partitioned-running 0 "" -- test "$running" -eq 1
check partitioned-abandons 0 "" -- test "$lost" = 1
verdict=$(events_ok "$slow" "${addr[c]}")
check partition-once 0 "ok 2" -- echo "$verdict"
"$CRIRL" result --server "${addr[b]}" --job "$slow" --table "$dir/slow-after.csv" >/dev/null 2>&1
check partition-result-kept 0 "" -- cmp "$dir/slow-c.csv" "$dir/slow-after.csv"
check slow-reference 0 "ECO-Q" -- "$CRIRL" solve "${DATA[@]}" "${SLOW[@]}" --table "$dir/slow-ref.csv"
check partition-result-correct 0 "" -- cmp "$dir/slow-c.csv" "$dir/slow-ref.csv"

for r in b c; do
  kill -TERM "${pid[$r]}"; wait "${pid[$r]}"; rc=$?; unset "pid[$r]"
  check "sigterm-$r" 0 "" -- test "$rc" -eq 0
done
finish
