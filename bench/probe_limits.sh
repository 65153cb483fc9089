#!/usr/bin/env bash
# Re-measures issue 22's probe figures against a real crirl_server with
# tokens on a temp SQLite store (docs/operations.md, "Safety figures"):
# bench/probe_limits.py's bad-token matrix, WatchJob streams and concurrent
# uploads of one tenant, then TLS 1.0-1.3 and mTLS handshakes with openssl.
#   bench/probe_limits.sh [build dir] [streams] [uploads] [upload MB]
# (defaults: build 600 64 9). Not a test: it takes minutes and its figures
# are load-dependent.
set -u
B=${1:-build}
STREAMS=${2:-600}
UPLOADS=${3:-64}
MB=${4:-9}
SERVER=$PWD/$B/server/crirl_server
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/../tests/integration/lib.sh"
PYTHON=/usr/bin/python3

A=$(openssl rand -hex 16); Bt=$(openssl rand -hex 16)
printf '%s a\n%s b\n' "$A" "$Bt" >"$dir/tokens"
chmod 600 "$dir/tokens"
start_server "$dir/crirl.db" probe --auth-tokens-file "$dir/tokens" --max-dataset-mb 64
PYTHONPATH="$PWD/$B/client/python" "$PYTHON" "$HERE/probe_limits.py" "$addr" "$server_pid" \
  "$A" "$Bt" --streams "$STREAMS" --uploads "$UPLOADS" --upload-mb "$MB"
rc=$?
stop_server probe

# TLS: which protocol versions the server's port accepts, and mTLS without
# a client certificate.
openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost \
  -addext subjectAltName=DNS:localhost,IP:127.0.0.1 \
  -keyout "$dir/server.key" -out "$dir/server.pem" >/dev/null 2>&1
start_server "$dir/tls.db" tls --tls-cert "$dir/server.pem" --tls-key "$dir/server.key"
port=${addr##*:}
for v in tls1 tls1_1 tls1_2 tls1_3; do
  if echo | timeout 10 openssl s_client -connect "127.0.0.1:$port" -"$v" -alpn h2 \
      -CAfile "$dir/server.pem" >"$dir/$v.out" 2>&1; grep -aq "^New, TLS" "$dir/$v.out"; then
    echo "tls: -$v handshake accepted ($(sed -n "s/^New, \([^,]*\), Cipher is \(.*\)/\1 \2/p" "$dir/$v.out" | head -1))"
  else
    echo "tls: -$v handshake refused"
  fi
done
stop_server tls
kill -0 "$server_pid" 2>/dev/null
exit $rc
