#!/usr/bin/env bash
# Services the test suite needs, started for one run and stopped after it.
#
#   source scripts/services.sh
#   services_start            # exports AFFORD_TEST_POSTGRES_URL
#   trap services_stop EXIT
#
# PostgreSQL: Debian's `postgresql` package (installed with apt-get when run as root and missing),
# a throwaway cluster in a temp folder, listening only on a Unix socket in that folder (no TCP),
# run as the `postgres` user when this script runs as root. When it cannot start, the variable
# stays unset: the PostgreSQL tests then skip, or fail under CI=true.

_svc_say() { printf 'services: %s\n' "$*" >&2; }

_svc_pg_bin() {
    local d
    for d in $(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V -r); do
        [ -x "$d/initdb" ] && { printf '%s\n' "$d"; return 0; }
    done
    command -v initdb >/dev/null 2>&1 && { dirname "$(command -v initdb)"; return 0; }
    return 1
}

_svc_as_pg() {  # run a command as the unprivileged cluster owner
    if [ "$(id -u)" = 0 ]; then
        runuser -u postgres -- "$@"
    else
        "$@"
    fi
}

services_start() {
    local bin
    if ! bin="$(_svc_pg_bin)"; then
        if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
            _svc_say "apt-get install -y postgresql"
            DEBIAN_FRONTEND=noninteractive apt-get update -qq >&2 || true
            DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
                postgresql >&2 || _svc_say "could not install postgresql"
        fi
        bin="$(_svc_pg_bin)" || { _svc_say "PostgreSQL not available; its tests will skip"; return 0; }
    fi
    AFFORD_PG_DIR="$(mktemp -d /tmp/afford-pg.XXXXXX)"
    export AFFORD_PG_DIR AFFORD_PG_BIN="$bin"
    [ "$(id -u)" = 0 ] && chown postgres: "$AFFORD_PG_DIR"
    if ! _svc_as_pg "$bin/initdb" -D "$AFFORD_PG_DIR/data" -U afford --auth=trust \
            --no-sync -E UTF8 >"$AFFORD_PG_DIR/initdb.log" 2>&1; then
        _svc_say "initdb failed: $(tail -n 3 "$AFFORD_PG_DIR/initdb.log")"; return 0
    fi
    if ! _svc_as_pg "$bin/pg_ctl" -D "$AFFORD_PG_DIR/data" -l "$AFFORD_PG_DIR/server.log" -w \
            -o "-k $AFFORD_PG_DIR -c listen_addresses='' -c fsync=on" start >/dev/null; then
        _svc_say "PostgreSQL did not start: $(tail -n 3 "$AFFORD_PG_DIR/server.log")"; return 0
    fi
    export AFFORD_TEST_POSTGRES_URL="postgresql+psycopg://afford@/postgres?host=$AFFORD_PG_DIR"
    _svc_say "PostgreSQL on $AFFORD_PG_DIR (AFFORD_TEST_POSTGRES_URL)"
}

services_stop() {
    if [ -n "${AFFORD_PG_DIR:-}" ] && [ -d "$AFFORD_PG_DIR/data" ]; then
        _svc_as_pg "$AFFORD_PG_BIN/pg_ctl" -D "$AFFORD_PG_DIR/data" -m fast -w stop \
            >/dev/null 2>&1 || true
        rm -rf "$AFFORD_PG_DIR"
    fi
}
