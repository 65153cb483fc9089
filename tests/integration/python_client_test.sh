#!/usr/bin/env bash
# Python gRPC client against a real crirl_server: generates Python stubs from
# the proto at test time (protoc + Debian's grpc_python_plugin), starts the
# server on port 0 with a temp store and runs python_client_test.py
# (python3-grpcio, python3-protobuf).
# Usage: python_client_test.sh PROTO_DIR path/to/crirl path/to/crirl_server
set -u
PROTO_DIR=$1
CRIRL=$2  # unused here; kept for a uniform argument list
SERVER=$3
HERE=$(cd "$(dirname "$0")" && pwd)
# Debian's python3-grpcio lives in /usr/lib/python3/dist-packages: prefer the
# system interpreter over one earlier on PATH (pyenv, venv).
PYTHON=${PYTHON:-}
if [ -z "$PYTHON" ]; then
  if [ -x /usr/bin/python3 ]; then PYTHON=/usr/bin/python3; else PYTHON=python3; fi
fi
PLUGIN=${GRPC_PYTHON_PLUGIN:-/usr/bin/grpc_python_plugin}
source "$(dirname "$0")/lib.sh"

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
exit "$rc"
