# A sanrld cluster: three replicas on one PostgreSQL 15 database, behind nginx, reachable
# from this machine only (docs/cluster.md explains the model). From the repository root:
#
#   # the secrets, files beside this one (.gitignore keeps both out of commits)
#   printf '%s' "$(openssl rand -hex 32)" > docker/sanrl_token       && chmod 0644 docker/sanrl_token
#   printf '%s' "$(openssl rand -hex 32)" > docker/sanrl_db_password && chmod 0644 docker/sanrl_db_password
#   cp docker/sanrld.env.example docker/sanrld.env                    # optional
#
#   docker compose -f docker/compose.cluster.yaml up -d --build      # start (or update) all
#   docker compose -f docker/compose.cluster.yaml ps                 # health of each container
#   docker compose -f docker/compose.cluster.yaml logs -f sanrld-2   # one replica's log
#   curl -s http://127.0.0.1:8080/v1/health/ready                    # through nginx
#
#   # a replica failing: its runs resume on another after the lease (--lease, 10 s)...
#   docker compose -f docker/compose.cluster.yaml kill sanrld-2
#   # ...or leaving cleanly (SIGTERM): its runs are handed over at once
#   docker compose -f docker/compose.cluster.yaml stop sanrld-2
#   docker compose -f docker/compose.cluster.yaml start sanrld-2
#
#   # scaling: each replica has its own name (--replica, --advertise), so a fourth one is a
#   # copy of the sanrld-3 block below with 3 replaced by 4, plus a `server sanrld-4:8080`
#   # line in docker/nginx.cluster.conf; then `up -d` again (and `restart nginx`).
#
#   docker compose -f docker/compose.cluster.yaml down               # stop all, keep the data
#   docker compose -f docker/compose.cluster.yaml down -v            # stop all, delete the database
#
# Paths below are relative to this file's folder (docker/). The secret files are bind-mounted
# as they are on the host, so they must be readable by the sanrld user (uid 10001): hence 0644.
# The password is read from the file only: never put it in --db (sanrld refuses that, exit 2).
name: sanrl-cluster

# What every replica shares; each service below adds its name to the command.
x-sanrld: &sanrld
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: sanrl:latest
  restart: unless-stopped
  env_file:
    - path: ./sanrld.env
      required: false
  secrets:
    - sanrl_token
    - sanrl_db_password
  depends_on:
    postgres:
      condition: service_healthy
  # SIGTERM: the replica hands its runs to the others and exits; the default 10 s is short.
  stop_grace_period: 30s
  # No published port: the replicas are reached through nginx, and by each other over the
  # compose network at their --advertise address (stream relaying).
  expose:
    - "8080"
  healthcheck:
    # Liveness, not readiness: /v1/health/live is 200 whenever the process serves HTTP, also
    # while PostgreSQL is down, so an outage does not mark every replica unhealthy (and so
    # restarted by whatever watches Docker's health). nginx handles readiness itself: a
    # replica that is not ready answers 503, and nginx tries the next one (nginx.cluster.conf).
    # bash's /dev/tcp: no HTTP client in the image (see the Dockerfile).
    test:
      - CMD
      - bash
      - -c
      - >-
        exec 3<>/dev/tcp/127.0.0.1/8080 &&
        printf 'GET /v1/health/live HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n' >&3 &&
        timeout 4 head -n 1 <&3 | grep -q '^HTTP/1\.[01] 200'
    interval: 10s
    timeout: 5s
    start_period: 20s
    retries: 3

services:
  postgres:
    image: postgres:15
    restart: unless-stopped
    environment:
      POSTGRES_USER: sanrl
      POSTGRES_DB: sanrl
      POSTGRES_PASSWORD_FILE: /run/secrets/sanrl_db_password
    secrets:
      - sanrl_db_password
    volumes:
      - sanrl-pgdata:/var/lib/postgresql/data
    healthcheck:
      # Over TCP: during the first start's initdb the temporary server listens on the socket
      # only, so this is healthy only once the real server accepts the replicas' connections.
      test: ["CMD", "pg_isready", "-h", "127.0.0.1", "-p", "5432", "-U", "sanrl", "-d", "sanrl"]
      interval: 5s
      timeout: 5s
      start_period: 30s
      retries: 5

  sanrld-1:
    <<: *sanrld
    command:
      - --db
      - postgresql://sanrl@postgres:5432/sanrl
      - --db-password-file
      - /run/secrets/sanrl_db_password
      - --listen
      - 0.0.0.0:8080
      - --replica
      - sanrld-1
      - --advertise
      - http://sanrld-1:8080

  sanrld-2:
    <<: *sanrld
    command:
      - --db
      - postgresql://sanrl@postgres:5432/sanrl
      - --db-password-file
      - /run/secrets/sanrl_db_password
      - --listen
      - 0.0.0.0:8080
      - --replica
      - sanrld-2
      - --advertise
      - http://sanrld-2:8080

  sanrld-3:
    <<: *sanrld
    command:
      - --db
      - postgresql://sanrl@postgres:5432/sanrl
      - --db-password-file
      - /run/secrets/sanrl_db_password
      - --listen
      - 0.0.0.0:8080
      - --replica
      - sanrld-3
      - --advertise
      - http://sanrld-3:8080

  nginx:
    image: nginx:1.27
    restart: unless-stopped
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - ./nginx.cluster.conf:/etc/nginx/nginx.conf:ro
    # nginx resolves the upstream names when it starts, so it starts after the replicas exist.
    depends_on:
      sanrld-1:
        condition: service_healthy
      sanrld-2:
        condition: service_healthy
      sanrld-3:
        condition: service_healthy

volumes:
  sanrl-pgdata:

secrets:
  sanrl_token:
    file: ./sanrl_token
  sanrl_db_password:
    file: ./sanrl_db_password
