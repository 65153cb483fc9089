#!/usr/bin/env bash
# --log-format json: every line the server writes on stderr is one JSON
# object, also the lines of libprotobuf (a request whose string field is
# not UTF-8) and of gRPC core (a plaintext client on a TLS port), which used
# to print their own text lines.
# Usage: log_json_test.sh path/to/crirl_server
set -u
# Debian's python3-grpcio: the system interpreter, not one earlier on PATH.
if [ -x /usr/bin/python3 ]; then PYTHON=/usr/bin/python3; else PYTHON=python3; fi
source "$(dirname "$0")/lib.sh"
script_args SERVER -- "$@"

openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost \
  -addext subjectAltName=IP:127.0.0.1,DNS:localhost \
  -keyout "$dir/key.pem" -out "$dir/cert.pem" >/dev/null 2>&1
check cert 0 "" -- test -s "$dir/cert.pem"

# The gRPC status name of one unary call of raw request bytes (a Python
# bytes literal), or "no error".
raw_call_status() {  # ADDRESS METHOD PAYLOAD TIMEOUT_SECONDS
  "$PYTHON" - "$@" <<'PY'
import ast, sys, grpc
address, method, payload, timeout = sys.argv[1], sys.argv[2], ast.literal_eval(sys.argv[3]), float(sys.argv[4])
call = grpc.insecure_channel(address).unary_unary(method)
try:
    call(payload, timeout=timeout)
    print("no error")
except grpc.RpcError as e:
    print(e.code().name)
PY
}

start_server "$dir/plain.db" plain --log-format json
# GetJob with job_id = "\xff\xfe": a proto3 string that is not UTF-8.
check bad-utf8 0 "INVALID_ARGUMENT" -- raw_call_status "$addr" /crirl.v1.CrIrl/GetJob 'b"\x0a\x02\xff\xfe"' 20
stop_server plain

start_server "$dir/tls.db" tls --log-format json --tls-cert "$dir/cert.pem" --tls-key "$dir/key.pem"
check plaintext-on-tls 0 "UNAVAILABLE" -- raw_call_status "$addr" /crirl.v1.CrIrl/ListJobs 'b""' 5
stop_server tls

for log in plain tls; do
  check "$log-has-library-lines" 0 "" -- grep -qE '"msg":"(libprotobuf|grpc) ' "$dir/$log.err"
  check "$log-every-line-is-json" 0 "all json" -- "$PYTHON" - "$dir/$log.err" <<'PY'
import json, sys
bad = []
for n, line in enumerate(open(sys.argv[1], encoding="utf-8", errors="strict"), 1):
    try:
        obj = json.loads(line)
        assert {"time", "level", "logger", "msg"} <= set(obj)
    except Exception as e:
        bad.append(f"{n}: {line.rstrip()[:200]} ({e})")
print("\n".join(bad) if bad else "all json")
PY
done
finish
