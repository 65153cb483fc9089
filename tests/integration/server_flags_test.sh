#!/usr/bin/env bash
# crirl_server's flags: --help lists them (kebab-case) and exits 0,
# --version prints the CMake project version, an unknown flag or a bad
# value exits 2 naming it, and the old snake_case spellings still work.
# Usage: server_flags_test.sh path/to/crirl_server VERSION
set -u
source "$(dirname "$0")/lib.sh"
script_args SERVER VERSION -- "$@"

check "help" 0 "--max-dataset-mb" -- "$SERVER" --help
check "help-defaults" 0 "(default: 127.0.0.1:50051)" -- "$SERVER" --help
check "version" 0 "crirl_server $VERSION" -- "$SERVER" --version
check "unknown-flag" 2 "unknown flag --bogus" -- "$SERVER" --bogus
check "bad-value" 2 "--workers: \"many\"" -- "$SERVER" --workers=many
check "missing-value" 2 "--store needs a value" -- "$SERVER" --store
check "range" 2 "--max-dataset-mb: 0 must be in" -- "$SERVER" --max-dataset-mb 0
check "old-spelling-range" 2 "--max-dataset-mb: 0 must be in" -- "$SERVER" --max_dataset_mb=0
# The web view's listener (issue 26): HOST:PORT.
check "help-http" 0 "--http-listen" -- "$SERVER" --help
check "http-not-host-port" 2 "--http-listen: \"8080\" is not HOST:PORT" -- "$SERVER" --http-listen 8080
# The deploy files spell every server flag in kebab-case, and the server
# knows each one (a flag it does not know exits 2 before --help).
deploy=$(cd "$(dirname "$0")/../../deploy" && pwd)
mapfile -t deploy_flags < <(grep -ho -- '"--[a-z0-9-]*=[^"]*"' "$deploy"/docker-compose.yml "$deploy"/k8s/*.yaml | tr -d '"' | sort -u)
check "deploy-flags-found" 0 "" -- test "${#deploy_flags[@]}" -ge 5
check "deploy-flags-kebab-case" 1 "" -- grep -rqE -- '--[a-z0-9]+_[a-z0-9_]*' "$deploy"/docker-compose.yml "$deploy"/k8s
check "deploy-flags-known" 0 "Flags:" -- "$SERVER" "${deploy_flags[@]}" --help
# Both spellings start a server.
start_server "$dir/a.db" kebab --max-dataset-mb 1 --shutdown-grace-seconds=1
stop_server kebab
start_server "$dir/b.db" snake --max_dataset_mb 1 --shutdown_grace_seconds=1
stop_server snake
finish
