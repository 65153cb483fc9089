#!/usr/bin/env bash
# The connection flags (client/cli/remote_flags.h) over TLS against a real
# crirl_server: every command group that talks to a server takes them
# (list, datasets list, plot --job, eval --job), and a failed TLS handshake
# says which flag fixes it and exits 7 (docs/file-formats.md): a server
# certificate no --tls-ca trusts, and a server that wants a client
# certificate (--tls-client-ca) when none is given.
# Usage: tls_cli_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

# A CA, the server's certificate signed by it, a client certificate signed by
# it, and an unrelated self-signed certificate (the wrong CA).
ossl() { openssl "$@" >/dev/null 2>&1 || { echo "FAIL openssl $1"; exit 1; }; }
ossl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=crirl-test-ca \
  -keyout "$dir/ca.key" -out "$dir/ca.pem"
ossl req -newkey rsa:2048 -nodes -subj /CN=localhost -keyout "$dir/server.key" -out "$dir/server.csr"
printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\n' > "$dir/san.ext"
ossl x509 -req -in "$dir/server.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" -CAcreateserial \
  -days 1 -extfile "$dir/san.ext" -out "$dir/server.pem"
ossl req -newkey rsa:2048 -nodes -subj /CN=client -keyout "$dir/client.key" -out "$dir/client.csr"
ossl x509 -req -in "$dir/client.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" -CAcreateserial \
  -days 1 -out "$dir/client.pem"
ossl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=other -keyout "$dir/other.key" \
  -out "$dir/other.pem"

start_server "$dir/tls.db" tls --tls-cert "$dir/server.pem" --tls-key "$dir/server.key"
S=(--server "$addr" --timeout 20)
check list-tls 0 "JOB" -- "$CRIRL" list "${S[@]}" --tls-ca "$dir/ca.pem"
check datasets-list-tls 0 "DATASET" -- "$CRIRL" datasets list "${S[@]}" --tls-ca "$dir/ca.pem"
check untrusted-server 7 "pass --tls-ca with the PEM of the CA that signed it" -- \
  "$CRIRL" list "${S[@]}" --tls-ca "$dir/other.pem"
check untrusted-server-datasets 7 "pass --tls-ca" -- \
  "$CRIRL" datasets list "${S[@]}" --tls-ca "$dir/other.pem"
check plot-job-tls-flags 7 "pass --tls-ca" -- \
  "$CRIRL" plot taxi "${S[@]}" --tls-ca "$dir/other.pem" --job job-0 --out "$dir/p.svg"
check eval-job-tls-flags 7 "pass --tls-ca" -- \
  "$CRIRL" eval --env taxi "${S[@]}" --tls-ca "$dir/other.pem" --job job-0 --out "$dir/e"
check plaintext-to-tls 5 "UNAVAILABLE" -- "$CRIRL" list "${S[@]}"
stop_server tls

start_server "$dir/mtls.db" mtls --tls-cert "$dir/server.pem" --tls-key "$dir/server.key" \
  --tls-client-ca "$dir/ca.pem"
S=(--server "$addr" --timeout 20)
check mtls-without-client-cert 7 "pass --tls-cert and --tls-key" -- \
  "$CRIRL" list "${S[@]}" --tls-ca "$dir/ca.pem"
check mtls-with-client-cert 0 "JOB" -- "$CRIRL" list "${S[@]}" --tls-ca "$dir/ca.pem" \
  --tls-cert "$dir/client.pem" --tls-key "$dir/client.key"
stop_server mtls

# A key that is not the certificate's: refused at start-up naming both
# files (it read "cannot listen ... is another server using the port?").
check key-not-of-cert 1 "is not the private key of the certificate" -- \
  "$SERVER" --listen 127.0.0.1:0 --store "$dir/k.db" --tls-cert "$dir/server.pem" \
  --tls-key "$dir/other.key"
finish
