#!/usr/bin/env bash
# A throwaway PostgreSQL 15 server for the tests: initdb + pg_ctl in a temp
# directory, on 127.0.0.1 and a random free port, trust authentication for
# the superuser `crirl`. PostgreSQL refuses to run as root, so as root the
# server runs as the system user `crirl-pg` (created on first use).
#
#   postgres.sh start STATE_DIR   starts it; writes STATE_DIR/dsn (a libpq URI
#                                 of database `postgres`) and prints the DSN
#   postgres.sh stop STATE_DIR    stops it and removes STATE_DIR
#   postgres.sh createdb STATE_DIR NAME   creates database NAME, prints its DSN
#
# When PostgreSQL is not installed (no /usr/lib/postgresql/15/bin/initdb),
# `start` writes STATE_DIR/skipped with the reason and exits 0: the tests
# that need it then skip with that message. Any other failure exits 1.
# CTest runs `start` and `stop` as the FIXTURES_SETUP / FIXTURES_CLEANUP of
# the fixture `postgres` (tests/CMakeLists.txt); tests read STATE_DIR/dsn.
set -euo pipefail
PG_BIN=${PG_BIN:-/usr/lib/postgresql/15/bin}
RUN_AS=crirl-pg

cmd=${1:-}; state=${2:-}
if [ -z "$cmd" ] || [ -z "$state" ]; then
  echo "usage: postgres.sh start|stop|createdb STATE_DIR [NAME]" >&2; exit 2
fi

as_owner() {  # runs a PostgreSQL binary as the non-root owner of the cluster
  if [ "$(id -u)" -eq 0 ]; then runuser -u "$RUN_AS" -- "$@"; else "$@"; fi
}

free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

case "$cmd" in
  start)
    [ -f "$state/cluster" ] && "$0" stop "$state"  # a server left by an interrupted run
    rm -rf "$state"; mkdir -p "$state"
    if [ ! -x "$PG_BIN/initdb" ]; then
      echo "PostgreSQL 15 is not installed ($PG_BIN/initdb missing; deploy/install-deps.sh installs postgresql-15)" \
        > "$state/skipped"
      cat "$state/skipped"; exit 0
    fi
    # The cluster lives under /tmp, which the server's user can reach
    # whatever the permissions of the build tree; STATE_DIR/cluster names it.
    cluster=$(mktemp -d /tmp/crirl-pg.XXXXXX)
    echo "$cluster" > "$state/cluster"
    if [ "$(id -u)" -eq 0 ]; then
      id -u "$RUN_AS" >/dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin "$RUN_AS"
      chown "$RUN_AS" "$cluster"
    fi
    as_owner "$PG_BIN/initdb" -D "$cluster/data" -U crirl --auth=trust --encoding=UTF8 \
      --no-instructions --no-sync >"$state/initdb.log" 2>&1 || { cat "$state/initdb.log" >&2; exit 1; }
    # A port can be taken between choosing and binding: try a few.
    for _ in 1 2 3 4 5; do
      port=$(free_port)
      if as_owner "$PG_BIN/pg_ctl" -D "$cluster/data" -l "$cluster/server.log" -w -t 60 start \
          -o "-h 127.0.0.1 -p $port -k $cluster -c fsync=${PG_FSYNC:-off} -c max_connections=200 -c shared_buffers=64MB" \
          >/dev/null 2>&1; then
        echo "postgresql://crirl@127.0.0.1:$port/postgres" > "$state/dsn"
        cat "$state/dsn"; exit 0
      fi
    done
    echo "postgres.sh: the server did not start; log:" >&2; tail -20 "$cluster/server.log" >&2; exit 1
    ;;
  stop)
    if [ -f "$state/cluster" ]; then
      cluster=$(cat "$state/cluster")
      if [ -d "$cluster/data" ]; then
        as_owner "$PG_BIN/pg_ctl" -D "$cluster/data" -m immediate -w stop >/dev/null 2>&1 || true
      fi
      case "$cluster" in /tmp/crirl-pg.*) rm -rf "$cluster" ;; esac
    fi
    rm -rf "$state"
    ;;
  createdb)
    name=${3:?database name}
    dsn=$(cat "$state/dsn")
    "$PG_BIN/psql" -q -v ON_ERROR_STOP=1 "$dsn" -c "CREATE DATABASE \"$name\"" >/dev/null
    echo "${dsn%/postgres}/$name"
    ;;
  *)
    echo "postgres.sh: unknown command '$cmd'" >&2; exit 2
    ;;
esac
