#!/usr/bin/env bash
# A real PostgreSQL 15 for the tests (a CTest fixture: tests/CMakeLists.txt runs `start` before
# the tests that need it and `stop` after them).
#   postgres.sh start STATE   initdb into a fresh directory under /tmp, as a non-root user
#                             (postgres, or nobody) when run as root; start the server on a
#                             Unix socket there, no TCP; write its URI to the file STATE
#   postgres.sh stop STATE    stop it and remove the directory
#   postgres.sh down STATE    stop the server of STATE (fast shutdown: sessions are ended), keep its data
#   postgres.sh up STATE      start it again (a restart is down, then up)
# A machine without PostgreSQL 15 fails here, loudly: the tests that need it then fail too.
set -euo pipefail
command=${1:?usage: postgres.sh start|stop STATE}
state=${2:?usage: postgres.sh start|stop STATE}
bin=/usr/lib/postgresql/15/bin
if [ ! -x "$bin/initdb" ]; then
  echo "postgres.sh: PostgreSQL 15 is not installed ($bin/initdb); docker/install-deps.sh installs postgresql-15" >&2
  exit 1
fi
user=$(id -un)
if [ "$(id -u)" -eq 0 ]; then
  user=nobody
  id postgres >/dev/null 2>&1 && user=postgres
fi
as_user() {
  if [ "$(id -u)" -eq 0 ]; then runuser -u "$user" -- "$@"; else "$@"; fi
}
stop() {  # the server of a state file, if any (a run killed before its cleanup leaves one)
  [ -f "$state.dir" ] || return 0
  local dir; dir=$(cat "$state.dir")
  if [ -d "$dir/data" ]; then as_user "$bin/pg_ctl" -D "$dir/data" -m immediate -w stop >/dev/null 2>&1 || true; fi
  rm -rf "$dir" "$state" "$state.dir" "$state.password"
}

up() {
  as_user "$bin/pg_ctl" -D "$1/data" -l "$1/server.log" -w -t 60 \
    -o "-c listen_addresses='' -k $1 -c max_connections=300 -c fsync=off" start >/dev/null ||
    { cat "$1/server.log" >&2; exit 1; }
}

case "$command" in
  start)
    stop
    dir=$(mktemp -d /tmp/sanrl-pg.XXXXXX)
    echo "$dir" >"$state.dir"
    chmod 755 "$dir"
    [ "$(id -u)" -eq 0 ] && chown "$user" "$dir"
    as_user "$bin/initdb" -D "$dir/data" -U sanrl -A trust -E UTF8 --locale=C.UTF-8 --no-sync >"$dir/initdb.log" 2>&1 ||
      { cat "$dir/initdb.log" >&2; exit 1; }
    # The tests' own role needs no password; any other role logs in with one (scram), so a
    # test can give a wrong one: sanrl_password, whose password is in the file STATE.password.
    printf 'local all sanrl trust\nlocal all all scram-sha-256\n' >"$dir/data/pg_hba.conf"
    up "$dir"
    echo "postgresql:///postgres?host=$dir&user=sanrl" >"$state"
    password=$(od -An -N12 -tx1 /dev/urandom | tr -d ' \n')
    as_user "$bin/psql" -q -h "$dir" -U sanrl -d postgres -c "CREATE ROLE sanrl_password LOGIN PASSWORD '$password'"
    echo "$password" >"$state.password"
    echo "postgres.sh: PostgreSQL $("$bin/postgres" --version | awk '{print $3}') on $dir (as $user)"
    ;;
  stop)
    stop
    ;;
  down)
    as_user "$bin/pg_ctl" -D "$(cat "$state.dir")/data" -m fast -w -t 60 stop >/dev/null
    ;;
  up)
    up "$(cat "$state.dir")"
    ;;
  *)
    echo "postgres.sh: unknown command $command (start, stop, down or up)" >&2
    exit 2
    ;;
esac
