#!/usr/bin/env bash
# Python gRPC client against a real crirl_server: generates Python stubs from
# the proto at test time (protoc + Debian's grpc_python_plugin), starts the
# server on port 0 with a temp store and runs python_client_test.py
# (python3-grpcio, python3-protobuf).
# Usage: python_client_test.sh PROTO_DIR path/to/crirl path/to/crirl_server
set -u
HERE=$(cd "$(dirname "$0")" && pwd)
# Debian's python3-grpcio lives in /usr/lib/python3/dist-packages: prefer the
# system interpreter over one earlier on PATH (pyenv, venv).
PYTHON=${PYTHON:-}
if [ -z "$PYTHON" ]; then
  if [ -x /usr/bin/python3 ]; then PYTHON=/usr/bin/python3; else PYTHON=python3; fi
fi
PLUGIN=${GRPC_PYTHON_PLUGIN:-/usr/bin/grpc_python_plugin}
source "$(dirname "$0")/lib.sh"
script_args PROTO_DIR CRIRL SERVER -- "$@"  # CRIRL: the CLI, for the TLS round trip

if ! "$PYTHON" -c 'import grpc, google.protobuf' 2>/dev/null; then
  echo "FAIL $PYTHON cannot import grpc / google.protobuf (apt-get install python3-grpcio python3-protobuf)"
  exit 1
fi
mkdir -p "$dir/stubs"
if ! protoc -I"$PROTO_DIR" -I/usr/include --python_out="$dir/stubs" --grpc_python_out="$dir/stubs" \
    --plugin=protoc-gen-grpc_python="$PLUGIN" crirl/v1/crirl.proto; then
  echo "FAIL protoc could not generate the Python stubs"; exit 1
fi

start_server "$dir/crirl.db" server

"$PYTHON" "$HERE/python_client_test.py" "$dir/stubs" "$addr"
rc=$?
if [ "$rc" -ne 0 ]; then echo "server log tail:"; tail -5 "$dir/server.err"; fi
kill -TERM "$server_pid"; wait "$server_pid"; server_rc=$?; server_pid=""
if [ "$server_rc" -ne 0 ]; then echo "FAIL sigterm: server exited $server_rc"; exit 1; fi
[ "$rc" -ne 0 ] && exit "$rc"

# TLS + bearer tokens: a self-signed certificate made now with the openssl CLI.
openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost \
  -addext "subjectAltName=IP:127.0.0.1,DNS:localhost" \
  -keyout "$dir/key.pem" -out "$dir/cert.pem" >/dev/null 2>&1 || { echo "FAIL openssl"; exit 1; }
token_a=python-tenant-a-0123456789abcdef
token_b=python-tenant-b-0123456789abcdef
printf '%s a\n%s b\n' "$token_a" "$token_b" > "$dir/tokens"
start_server "$dir/secure.db" secure --tls_cert "$dir/cert.pem" --tls_key "$dir/key.pem" \
  --auth_tokens_file "$dir/tokens"
"$PYTHON" "$HERE/python_client_test.py" "$dir/stubs" "$addr" "$dir/cert.pem" "$token_a" "$token_b"
rc=$?
# The CLI over the same TLS port: token from the environment, then none.
if ! CRIRL_TOKEN=$token_a "$CRIRL" list --server "$addr" --tls-ca "$dir/cert.pem" >"$dir/cli.out" 2>&1; then
  echo "FAIL cli over TLS with CRIRL_TOKEN:"; cat "$dir/cli.out"; rc=1
fi
if "$CRIRL" list --server "$addr" --tls-ca "$dir/cert.pem" >"$dir/cli2.out" 2>&1 ||
   ! grep -q UNAUTHENTICATED "$dir/cli2.out"; then
  echo "FAIL cli over TLS without a token:"; cat "$dir/cli2.out"; rc=1
fi
if [ "$rc" -ne 0 ]; then echo "server log tail:"; tail -5 "$dir/secure.err"; fi
kill -TERM "$server_pid"; wait "$server_pid"; server_rc=$?; server_pid=""
if [ "$server_rc" -ne 0 ]; then echo "FAIL sigterm (secure): server exited $server_rc"; exit 1; fi
exit "$rc"
