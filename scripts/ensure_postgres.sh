#!/usr/bin/env bash
# Make sure a throw-away PostgreSQL server for the tests is running; print its SQLAlchemy URL.
#
#   export CAMTRACK_TEST_POSTGRES_URL="$(bash scripts/ensure_postgres.sh)"
#
# Idempotent: the first call installs Debian's postgresql if it is missing (apt-get, needs
# root), creates a cluster in $CAMTRACK_PG_DIR (default /tmp/camtrack-pg, owned by the
# postgres user) listening on 127.0.0.1 only, on a free port, with trust auth, and creates
# the database camtrack_test; later calls find it running and only print the URL. If the
# server cannot be started the script exits non-zero (the tests that need it then fail).
set -euo pipefail

PGDIR="${CAMTRACK_PG_DIR:-/tmp/camtrack-pg}"
DB=camtrack_test
log() { echo "ensure_postgres: $*" >&2; }

as_pg() {
    if [ "$(id -u)" = "$(id -u postgres 2>/dev/null || echo x)" ]; then "$@"
    elif command -v runuser >/dev/null; then runuser -u postgres -- "$@"
    else su postgres -s /bin/sh -c "$(printf '%q ' "$@")"; fi
}

bindir() { ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1; }

if [ -z "$(bindir)" ]; then
    if [ "$(id -u)" != 0 ]; then log "postgresql is not installed and we are not root"; exit 1; fi
    log "installing postgresql (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q postgresql >/dev/null 2>&1 || { apt-get update -q >/dev/null && apt-get install -y -q postgresql >/dev/null; }
fi
BIN="$(bindir)"
[ -x "$BIN/pg_ctl" ] || { log "no pg_ctl under /usr/lib/postgresql/*/bin"; exit 1; }

url() { echo "postgresql+psycopg://postgres@127.0.0.1:$(cat "$PGDIR/port")/$DB"; }

running() {
    [ -f "$PGDIR/port" ] && [ -d "$PGDIR/data" ] && as_pg "$BIN/pg_ctl" -D "$PGDIR/data" status >/dev/null 2>&1 \
        && "$BIN/pg_isready" -q -h 127.0.0.1 -p "$(cat "$PGDIR/port")" -t 5
}

free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

if ! running; then
    mkdir -p "$PGDIR"
    chown postgres: "$PGDIR" 2>/dev/null || true
    chmod 700 "$PGDIR"
    if [ ! -f "$PGDIR/data/PG_VERSION" ]; then
        rm -rf "$PGDIR/data"
        as_pg "$BIN/initdb" -D "$PGDIR/data" -U postgres --auth=trust -E UTF8 --locale=C.UTF-8 >"$PGDIR/initdb.log" 2>&1 \
            || { cat "$PGDIR/initdb.log" >&2; exit 1; }
    fi
    as_pg "$BIN/pg_ctl" -D "$PGDIR/data" stop -m fast >/dev/null 2>&1 || true
    free_port >"$PGDIR/port"
    chown postgres: "$PGDIR/port" 2>/dev/null || true
    mkdir -p "$PGDIR/sock" && chown postgres: "$PGDIR/sock" 2>/dev/null || true
    as_pg "$BIN/pg_ctl" -D "$PGDIR/data" -l "$PGDIR/server.log" -w -t 60 \
        -o "-c listen_addresses=127.0.0.1 -p $(cat "$PGDIR/port") -k $PGDIR/sock -c max_connections=200 -c fsync=on" \
        start >/dev/null || { tail -20 "$PGDIR/server.log" >&2; exit 1; }
fi

PORT="$(cat "$PGDIR/port")"
if ! as_pg "$BIN/psql" -h 127.0.0.1 -p "$PORT" -U postgres -tAc "SELECT 1 FROM pg_database WHERE datname = '$DB'" | grep -q 1; then
    as_pg "$BIN/createdb" -h 127.0.0.1 -p "$PORT" -U postgres "$DB"
fi
url
