# Shared helpers of the integration test scripts; `source` it, then name the
# script's arguments with `script_args` (CRIRL, and SERVER for the server
# helpers). Provides a temp dir `$dir` removed on exit (with any server still
# running killed), `check`, `start_server` / `stop_server` and `finish`,
# which prints the "N passed, M failed" line and returns non-zero on failure.
dir=$(mktemp -d)
server_pid=""
passed=0; failed=0
cleanup() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then kill -KILL "$server_pid"; fi
  rm -rf "$dir"
}
trap cleanup EXIT

# script_args NAME... -- "$@": the script's arguments, in order, into the
# variables NAME...; a missing one ends the script (exit 2) with a usage line.
script_args() {
  local names=()
  while [ "$1" != "--" ]; do names+=("$1"); shift; done
  shift
  if [ $# -lt ${#names[@]} ]; then
    echo "usage: $(basename "$0") ${names[*]}" >&2
    exit 2
  fi
  local name
  for name in "${names[@]}"; do printf -v "$name" '%s' "$1"; shift; done
}

check() {  # name expected_exit expected_substring -- command...
  local name=$1 want=$2 sub=$3; shift 4
  local out; out=$("$@" 2>&1); local rc=$?
  if [ "$rc" -eq "$want" ] && grep -qF -- "$sub" <<<"$out"; then
    passed=$((passed+1))
  else
    failed=$((failed+1)); echo "FAIL $name: exit $rc (want $want, output containing '$sub'), output:"
    echo "$out" | tail -8
  fi
}

# start_server STORE LOGNAME [flags...]: crirl_server on 127.0.0.1:0 with one
# worker, logs in $dir/LOGNAME.{out,err}; sets server_pid and addr (read from
# its "listening on HOST:PORT" line). Ends the script if it does not start.
start_server() {
  local store=$1 name=$2; shift 2
  "$SERVER" --listen 127.0.0.1:0 --store "$store" --workers 1 "$@" \
    >"$dir/$name.out" 2>"$dir/$name.err" &
  server_pid=$!
  addr=""
  for _ in $(seq 1 300); do
    addr=$(sed -n 's/^listening on //p' "$dir/$name.out" | head -1)
    [ -n "$addr" ] && break
    kill -0 "$server_pid" 2>/dev/null || break
    sleep 0.1
  done
  if [ -z "$addr" ]; then
    echo "FAIL server ($name) did not report its address; stderr:"; cat "$dir/$name.err"
    echo "$passed passed, $((failed+1)) failed"; exit 1
  fi
}

# stop_server LOGNAME: SIGTERM; a clean exit (0) counts as a passed check.
stop_server() {
  kill -TERM "$server_pid"; wait "$server_pid"; local rc=$?; server_pid=""
  if [ "$rc" -eq 0 ]; then passed=$((passed+1)); else
    failed=$((failed+1)); echo "FAIL sigterm ($1): server exited $rc"; tail -5 "$dir/$1.err"
  fi
}

finish() {
  echo "$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
