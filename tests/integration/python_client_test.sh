#!/usr/bin/env bash
# Python gRPC client against a real crirl_server: the stubs are the build
# tree's (CMake target crirl_python, build/client/python: the one place the
# build generates them), the server runs on port 0 with a temp store and
# python_client_test.py drives it (python3-grpcio, python3-protobuf).
# Usage: python_client_test.sh PYTHON_PACKAGE_DIR path/to/crirl path/to/crirl_server
set -u
HERE=$(cd "$(dirname "$0")" && pwd)
# Debian's python3-grpcio lives in /usr/lib/python3/dist-packages: prefer the
# system interpreter over one earlier on PATH (pyenv, venv).
PYTHON=${PYTHON:-}
if [ -z "$PYTHON" ]; then
  if [ -x /usr/bin/python3 ]; then PYTHON=/usr/bin/python3; else PYTHON=python3; fi
fi
source "$(dirname "$0")/lib.sh"
script_args PACKAGE_DIR CRIRL SERVER -- "$@"  # CRIRL: the CLI, for the TLS round trip

if ! "$PYTHON" -c 'import grpc, google.protobuf' 2>/dev/null; then
  echo "FAIL $PYTHON cannot import grpc / google.protobuf (apt-get install python3-grpcio python3-protobuf)"
  exit 1
fi
if [ ! -f "$PACKAGE_DIR/crirl/v1/crirl_pb2_grpc.py" ]; then
  echo "FAIL no stubs in $PACKAGE_DIR/crirl/v1 (build the crirl_python target)"; exit 1
fi

start_server "$dir/crirl.db" server

"$PYTHON" "$HERE/python_client_test.py" "$PACKAGE_DIR" "$addr"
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
"$PYTHON" "$HERE/python_client_test.py" "$PACKAGE_DIR" "$addr" "$dir/cert.pem" "$token_a" "$token_b"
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
