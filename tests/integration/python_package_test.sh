#!/usr/bin/env bash
# The crirl Python package against a real crirl_server: installs
# client/python offline (pip install --no-build-isolation --no-deps --target,
# from a copy so the source tree stays clean; setup.py generates the stubs
# with protoc + grpc_python_plugin), checks that the build tree's copy
# (PYTHONPATH=build/client/python) imports too, writes the h5py/numpy
# fixtures and runs python_package_test.py.
# Usage: python_package_test.sh SOURCE_DIR BUILD_PY_DIR path/to/crirl_server
set -u
HERE=$(cd "$(dirname "$0")" && pwd)
PYTHON=${PYTHON:-}
if [ -z "$PYTHON" ]; then
  if [ -x /usr/bin/python3 ]; then PYTHON=/usr/bin/python3; else PYTHON=python3; fi
fi
source "$HERE/lib.sh"
script_args SRC BUILD_PY SERVER -- "$@"

mkdir -p "$dir/pkg" "$dir/site" "$dir/fixtures"
cp -r "$SRC/client/python/." "$dir/pkg/"
rm -rf "$dir/pkg/build" "$dir/pkg"/*.egg-info
if ! CRIRL_PROTO_DIR="$SRC/proto" "$PYTHON" -m pip install -q --no-build-isolation --no-deps \
    --no-index --target "$dir/site" "$dir/pkg" >"$dir/pip.log" 2>&1; then
  echo "FAIL pip install --no-build-isolation --no-deps client/python:"; tail -15 "$dir/pip.log"
  echo "0 passed, 1 failed"; exit 1
fi
passed=$((passed+1))
if PYTHONPATH="$BUILD_PY" "$PYTHON" -c 'import crirl, crirl.v1.crirl_pb2_grpc; assert crirl.Client' 2>"$dir/import.err"; then
  passed=$((passed+1))
else
  failed=$((failed+1)); echo "FAIL build-tree package does not import:"; cat "$dir/import.err"
fi
if ! "$PYTHON" "$SRC/tests/core/formats/make_fixtures.py" "$dir/fixtures" >/dev/null; then
  echo "FAIL make_fixtures.py (python3-h5py, python3-numpy)"; echo "$passed passed, 1 failed"; exit 1
fi

start_server "$dir/crirl.db" server
PYTHONPATH="$dir/site" "$PYTHON" "$HERE/python_package_test.py" "$dir/fixtures" "$addr" >"$dir/py.out" 2>&1
rc=$?
cat "$dir/py.out" | grep -v ' passed, ' || true
py_line=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' "$dir/py.out" | tail -1)
if [ -n "$py_line" ]; then
  passed=$((passed + $(echo "$py_line" | cut -d' ' -f1)))
  failed=$((failed + $(echo "$py_line" | cut -d' ' -f3)))
fi
if [ "$rc" -ne 0 ] && [ -z "$py_line" ]; then failed=$((failed+1)); fi
if [ "$rc" -ne 0 ]; then echo "server log tail:"; tail -5 "$dir/server.err"; fi
stop_server server

# Tokens: the same package against a server with --auth-tokens-file.
TOKEN_A=0123456789abcdef0123456789abcdef
TOKEN_B=fedcba9876543210fedcba9876543210
printf '%s a\n%s b\n' "$TOKEN_A" "$TOKEN_B" >"$dir/tokens"
start_server "$dir/tokens.db" tokens --auth-tokens-file "$dir/tokens"
PYTHONPATH="$dir/site" "$PYTHON" "$HERE/python_tokens_test.py" "$addr" "$TOKEN_A" "$TOKEN_B" \
  >"$dir/tokens.out" 2>&1
rc=$?
grep -v ' passed, ' "$dir/tokens.out" || true
py_line=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' "$dir/tokens.out" | tail -1)
if [ -n "$py_line" ]; then
  passed=$((passed + $(echo "$py_line" | cut -d' ' -f1)))
  failed=$((failed + $(echo "$py_line" | cut -d' ' -f3)))
fi
if [ "$rc" -ne 0 ] && [ -z "$py_line" ]; then failed=$((failed+1)); fi
stop_server tokens
finish
