#!/usr/bin/env bash
# Builds docker/Dockerfile and checks the image, without a Docker engine or an image registry:
# Debian's buildah and podman (rootful, chroot isolation), base images made from Debian's
# archive with mmdebstrap. As root, from anywhere:   bash docker/verify.sh [options]
#
#   1. build the image (--format docker, so the HEALTHCHECK is kept)
#   2. run it with a named volume, published on loopback only
#   3. wait for its health check (podman healthcheck run)
#   4. create an agent, train 50 episodes, read them back
#   5. restart the container and find the agent and its 50 episodes still there
#   6. check that sanrld inside runs as a non-root uid
#
# Idempotent: tools are installed if missing, base images made only if absent, the image's
# layers are cached (a second run with the same sources rebuilds nothing; after a change, the
# compile step runs again with its ccache mount, about 20 s). Containers and the volume it makes are
# removed at the end; images are kept unless --rm-images.
#
# Options:
#   --rm-images     also remove sanrl:verify, the build's cached layers and the base images
#   --no-cache      rebuild every layer (base images are kept)
#   --compose       also build the images of docker/compose.yaml and docker/compose.cluster.yaml
#                   with podman-compose (it cannot start them: see below)
#   --cluster       also start compose.cluster.yaml's shape in a podman pod: PostgreSQL 15 (a
#                   local stand-in image from Debian's postgresql-15, as postgres:15 needs a
#                   registry) and two replicas; a run trained on one is read on the other
# Environment:
#   SANRL_VERIFY_PORT      loopback port for the container (default 18080)
#   SANRL_VERIFY_STORAGE   containers-storage driver, overlay or vfs (default: overlay if it
#                          works here, else vfs)
#   SANRL_VERIFY_CA        CA bundle given to the build as the optional secret host_ca, for
#                          npm behind a TLS-inspecting proxy (default
#                          /etc/ssl/certs/ca-certificates.crt; "" for none). Never in the image.
# Not in .ci/run: it takes minutes (the image compiles sanrl in Release). Run it before
# changing docker/ or the dependency script, and before cutting a release.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
port=${SANRL_VERIFY_PORT:-18080}
ca=${SANRL_VERIFY_CA-/etc/ssl/certs/ca-certificates.crt}
image=localhost/sanrl:verify
ctr=sanrl-verify
vol=sanrl-verify
rm_images=0 no_cache=0 compose=0 cluster=0
for a in "$@"; do
  case $a in
    --rm-images) rm_images=1 ;;
    --no-cache) no_cache=1 ;;
    --compose) compose=1 ;;
    --cluster) cluster=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "verify: unknown option $a" >&2; exit 2 ;;
  esac
done
[ "$(id -u)" -eq 0 ] || { echo "verify: run as root (rootful podman/buildah)" >&2; exit 2; }

t0=$(date +%s)
tstep=$t0
timings=()
step() {  # step NAME: ends the previous step, prints and records its time
  local now; now=$(date +%s)
  if [ -n "${cur:-}" ]; then
    timings+=("$(printf '%-34s %5d s' "$cur" $((now - tstep)))")
    echo "verify: -- $cur: $((now - tstep)) s"
  fi
  cur=$1 tstep=$now
  [ -z "$cur" ] || echo "verify: == $cur"
}
fail() { echo "verify: FAIL: $*" >&2; exit 1; }

# ---- tools ----
step "tools"
need=()
for p in podman buildah mmdebstrap curl jq python3; do
  command -v "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ "${#need[@]}" -gt 0 ]; then
  echo "verify: installing ${need[*]}"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${need[@]}" \
    || { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${need[@]}"; }
fi
if [ -z "${SANRL_VERIFY_STORAGE:-}" ]; then
  # overlay (the default) needs a filesystem overlayfs can stack on; in some containers only
  # vfs works
  SANRL_VERIFY_STORAGE=vfs
  if c=$(buildah from scratch 2>/dev/null); then
    buildah mount "$c" >/dev/null 2>&1 && SANRL_VERIFY_STORAGE=overlay
    buildah rm "$c" >/dev/null 2>&1 || true
  fi
fi
# No flag for the default driver: podman records the driver it was first run with and refuses
# another one, also "" (none given) against an explicit "overlay".
sd=()
[ "$SANRL_VERIFY_STORAGE" = overlay ] || sd=(--storage-driver "$SANRL_VERIFY_STORAGE")
echo "verify: storage driver $SANRL_VERIFY_STORAGE"
pm() { podman "${sd[@]}" "$@"; }
ba() { buildah "${sd[@]}" "$@"; }

cleanup() {
  pm pod rm -f -t 5 sanrl-verify-cluster >/dev/null 2>&1 || true
  pm volume rm -f sanrl-verify-pg >/dev/null 2>&1 || true
  pm secret rm sanrl_db_password >/dev/null 2>&1 || true
  pm rm -f -t 5 "$ctr" >/dev/null 2>&1 || true
  pm volume rm -f "$vol" >/dev/null 2>&1 || true
  pm secret rm sanrl_token >/dev/null 2>&1 || true
}
trap 'rc=$?; [ $rc -eq 0 ] || { echo "verify: container log (last 40 lines):" >&2; pm logs --tail 40 "$ctr" >&2 2>/dev/null || true; }; cleanup; rm -f "${conf:-}"; exit $rc' EXIT

# ---- base images: debian:12 and debian:12-slim from Debian's archive ----
# As the official images: variant minbase, bookworm + bookworm-updates + bookworm-security,
# no apt lists, CMD bash. For -slim, the dpkg path excludes of debuerreotype's slimify (docs
# but copyrights, man pages, info, locales, lintian), kept in /etc/dpkg/dpkg.cfg.d so the
# packages installed later are slim too.
mirrors=(
  "deb http://deb.debian.org/debian bookworm main"
  "deb http://deb.debian.org/debian bookworm-updates main"
  "deb http://deb.debian.org/debian-security bookworm-security main"
)
slim=(
  --dpkgopt='path-exclude=/usr/share/doc/*'
  --dpkgopt='path-include=/usr/share/doc/*/copyright'
  --dpkgopt='path-exclude=/usr/share/man/*'
  --dpkgopt='path-exclude=/usr/share/groff/*'
  --dpkgopt='path-exclude=/usr/share/info/*'
  --dpkgopt='path-exclude=/usr/share/locale/*'
  --dpkgopt='path-include=/usr/share/locale/locale.alias'
  --dpkgopt='path-exclude=/usr/share/lintian/*'
  --dpkgopt='path-exclude=/usr/share/linda/*'
)
make_base() {  # make_base TAG [mmdebstrap options]
  local tag=$1; shift
  local tar; tar=$(mktemp --suffix=.tar)
  timeout 1200 mmdebstrap --quiet --variant=minbase "$@" bookworm "$tar" "${mirrors[@]}" \
    && pm import --change 'CMD ["bash"]' "$tar" "docker.io/library/debian:$tag" >/dev/null
  local rc=$?
  rm -f "$tar"
  return $rc
}
step "base images"
pids=()
for tag in 12 12-slim; do
  if pm image exists "docker.io/library/debian:$tag"; then
    echo "verify: debian:$tag present"
    continue
  fi
  echo "verify: making debian:$tag with mmdebstrap"
  if [ "$tag" = 12 ]; then make_base "$tag" & else make_base "$tag" "${slim[@]}" & fi
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p" || fail "mmdebstrap or podman import failed"; done
pm images --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep 'library/debian' || true

# ---- 1. build ----
# buildah (what `podman build` runs): chroot isolation and the host's network, which work as
# root inside a container; --format docker keeps the HEALTHCHECK (OCI has none); --layers
# caches each step. The CA bundle is a build secret: mounted for the step running npm only.
build_args=(--isolation chroot --network host --format docker --layers)
[ "$no_cache" = 0 ] || build_args+=(--no-cache)
if [ -n "$ca" ]; then
  [ -r "$ca" ] || fail "SANRL_VERIFY_CA=$ca is not readable"
  build_args+=(--secret "id=host_ca,src=$ca")
fi
build() {  # build TAG: docker/Dockerfile from the repository root
  timeout 5400 buildah "${sd[@]}" bud "${build_args[@]}" -f "$repo/docker/Dockerfile" -t "$1" "$repo"
}
step "1. build $image"
build "$image"
pm image inspect --format '{{json .Config.Healthcheck}}' "$image" | grep -q '/v1/health' \
  || fail "the image has no HEALTHCHECK (built without --format docker?)"
if [ -n "$ca" ]; then
  # The secret is in no layer of the image: no copy of the bundle, no /run/secrets/host_ca.
  mnt=$(pm image mount "$image")
  leak=$(find "$mnt" -xdev -type f -size "$(stat -L -c %s "$ca")c" -exec cmp -s "$ca" {} \; -print -quit)
  [ -e "$mnt/run/secrets/host_ca" ] && leak+=" /run/secrets/host_ca"
  pm image unmount "$image" >/dev/null
  [ -z "$leak" ] || fail "the host's CA bundle is in the image: $leak"
  echo "verify: the CA bundle is not in the image"
fi

# ---- 2. run, with a named volume and a token, on loopback ----
step "2. run"
cleanup
token=$(head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n')
pm secret rm sanrl_token >/dev/null 2>&1 || true
printf '%s' "$token" | pm secret create sanrl_token - >/dev/null
pm volume create "$vol" >/dev/null
# What podman needs when it is itself in a container (as these machines are):
# - podman's default RLIMIT_NOFILE (1048576) is above the hard limit here, and raising it needs
#   CAP_SYS_RESOURCE ("crun: setrlimit `RLIMIT_NOFILE`: Operation not permitted"): the
#   container gets the limits it can have (RLIMIT_NPROC at its hard limit was refused too,
#   "setrlimit `RLIMIT_NPROC`: Operation not permitted": 4096);
# - crun refuses a hybrid cgroup v1/v2 host ("crun: cgroups in hybrid mode not supported, drop
#   all controllers from cgroupv2"), runc does not;
# - no systemd: podman logs that it cannot make the health check's timer, and the health check
#   is run by `podman healthcheck run` below.
# The pod's infra container takes no --ulimit, so these go in a containers.conf of podman's
# own (CONTAINERS_CONF), for every container it starts here.
nproc=$(ulimit -Hu)
[ "$nproc" = unlimited ] || [ "$nproc" -gt 4096 ] && nproc=4096
conf=$(mktemp --suffix=.conf)
printf '[containers]\ndefault_ulimits = ["nofile=%s:%s", "nproc=%s:%s"]\n' \
  "$(ulimit -Hn)" "$(ulimit -Hn)" "$nproc" "$nproc" > "$conf"
if grep -q ' /sys/fs/cgroup/unified cgroup2 ' /proc/mounts; then
  command -v runc >/dev/null 2>&1 || DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends runc
  printf '[engine]\nruntime = "runc"\n' >> "$conf"
fi
export CONTAINERS_CONF=$conf
pm run -d --name "$ctr" -v "$vol:/var/lib/sanrl" -p "127.0.0.1:$port:8080" \
  --secret sanrl_token,mode=0444 "$image" >/dev/null
url=http://127.0.0.1:$port
auth=(-H "Authorization: Bearer $token")
api() {  # api METHOD PATH [JSON]: the body, fails on an HTTP error
  local m=$1 p=$2; shift 2
  curl -fsS --max-time 10 -X "$m" "${auth[@]}" -H 'Content-Type: application/json' \
    ${1:+--data "$1"} "$url$p"
}

# ---- 3. health ----
wait_healthy() {  # the image's HEALTHCHECK, run by podman, until healthy (60 s at most)
  local i
  for i in $(seq 60); do
    [ "$(pm inspect --format '{{.State.Running}}' "$ctr" 2>/dev/null)" = true ] || fail "the container stopped"
    if pm healthcheck run "$ctr" >/dev/null 2>&1; then
      echo "verify: healthy after ${i} tries: $(pm inspect --format '{{.State.Health.Status}}' "$ctr")"
      curl -fsS --max-time 5 "$url/v1/health" >/dev/null || fail "healthy in the container, but $url/v1/health does not answer"
      return 0
    fi
    sleep 1
  done
  fail "not healthy after 60 s"
}
step "3. health check"
wait_healthy

# ---- 4. an agent, 50 training episodes, read back ----
step "4. agent, train 50, read back"
agent=$(api POST /v1/agents '{"name":"verify","network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":7}' | jq -r .id)
[ -n "$agent" ] && [ "$agent" != null ] || fail "no agent id"
run=$(api POST "/v1/agents/$agent/runs" '{"mode":"train","episodes":50,"pace":"max"}' | jq -r .id)
status=
for _ in $(seq 120); do
  status=$(api GET "/v1/agents/$agent/runs/$run" | jq -r .status)
  case $status in completed) break ;; queued|running) sleep 0.5 ;; *) fail "run $run: $status" ;; esac
done
[ "$status" = completed ] || fail "run $run not completed after 60 s ($status)"
episodes() { api GET "/v1/agents/$agent/episodes?limit=100" | jq '[.total, (.items | length)] | @tsv' -r; }
got=$(episodes)
[ "$got" = "50	50" ] || fail "episodes (total, items): $got, not 50 50"
echo "verify: agent $agent, run $run completed, 50 episodes read back"

# ---- 5. restart: the agent and its episodes are on the volume ----
step "5. restart, read back again"
pm restart -t 20 "$ctr" >/dev/null
wait_healthy
[ "$(api GET "/v1/agents/$agent" | jq -r .name)" = verify ] || fail "agent $agent gone after the restart"
got=$(episodes)
[ "$got" = "50	50" ] || fail "after the restart, episodes (total, items): $got, not 50 50"
echo "verify: after the restart, agent $agent and its 50 episodes are there"

# ---- 6. non-root ----
step "6. non-root"
pid=$(pm inspect --format '{{.State.Pid}}' "$ctr")
comm=$(cat "/proc/$pid/comm")
uid=$(awk '/^Uid:/{print $2}' "/proc/$pid/status")
[ "$comm" = sanrld ] || fail "the container's process is $comm, not sanrld"
[ "$uid" != 0 ] || fail "sanrld runs as root"
[ "$(pm exec "$ctr" id -u)" = "$uid" ] || fail "podman exec id -u is not $uid"
echo "verify: sanrld (pid $pid on the host) runs as uid $uid"
pm top "$ctr" user pid comm 2>/dev/null || true

# ---- the cluster: PostgreSQL and two replicas in a pod ----
if [ "$cluster" = 1 ]; then
  step "cluster: postgres + 2 replicas in a pod"
  pgimg=localhost/sanrl-verify-postgres:15
  if ! pm image exists "$pgimg"; then
    pgdir=$(mktemp -d)
    cat > "$pgdir/Containerfile" <<'PG'
FROM debian:12-slim
RUN apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends postgresql-15 \
 && rm -rf /var/lib/apt/lists/* && install -d -o postgres -g postgres /var/lib/postgresql/data
USER postgres
ENV PGDATA=/var/lib/postgresql/data
# What postgres:15 does with POSTGRES_USER/DB/PASSWORD_FILE: a first start makes the cluster.
ENTRYPOINT ["/bin/sh", "-c", "b=/usr/lib/postgresql/15/bin; if [ ! -s \"$PGDATA/PG_VERSION\" ]; then $b/initdb -D \"$PGDATA\" -U sanrl --pwfile=/run/secrets/sanrl_db_password -A scram-sha-256 >/dev/null && echo 'CREATE DATABASE sanrl' | $b/postgres --single -D \"$PGDATA\" postgres >/dev/null; fi; exec $b/postgres -D \"$PGDATA\" -c listen_addresses=127.0.0.1 -c unix_socket_directories=/tmp"]
PG
    ba bud --isolation chroot --network host --format docker --layers -t "$pgimg" "$pgdir" >/dev/null
    rm -rf "$pgdir"
  fi
  # The pod shares one network namespace, so each replica has its own port; they listen on
  # every address of the pod (its published ports reach its address, not its loopback), and
  # are published on the host's loopback only. PostgreSQL listens on the pod's loopback.
  head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' | pm secret create sanrl_db_password - >/dev/null
  pm pod create --name sanrl-verify-cluster -p "127.0.0.1:$((port + 1)):8081" -p "127.0.0.1:$((port + 2)):8082" >/dev/null
  pm run -d --pod sanrl-verify-cluster --name sanrl-verify-pg -v sanrl-verify-pg:/var/lib/postgresql/data \
    --secret sanrl_db_password,mode=0444 "$pgimg" >/dev/null
  for i in $(seq 60); do
    pm exec sanrl-verify-pg /usr/lib/postgresql/15/bin/pg_isready -q -h 127.0.0.1 -U sanrl -d sanrl && break
    [ "$i" -lt 60 ] || fail "postgres not ready after 60 s"
    sleep 1
  done
  for r in 1 2; do
    pm run -d --pod sanrl-verify-cluster --name "sanrl-verify-r$r" \
      --secret sanrl_token,mode=0444 --secret sanrl_db_password,mode=0444 "$image" \
      --db postgresql://sanrl@127.0.0.1:5432/sanrl --db-password-file /run/secrets/sanrl_db_password \
      --listen "0.0.0.0:808$r" --replica "r$r" --advertise "http://127.0.0.1:808$r" >/dev/null
  done
  for r in 1 2; do
    for i in $(seq 60); do
      curl -fsS --max-time 2 "http://127.0.0.1:$((port + r))/v1/health/ready" >/dev/null 2>&1 && break
      [ "$i" -lt 60 ] || fail "replica r$r not ready after 60 s"
      sleep 1
    done
  done
  url=http://127.0.0.1:$((port + 1))
  agent=$(api POST /v1/agents '{"name":"verify-cluster","network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":7}' | jq -r .id)
  run=$(api POST "/v1/agents/$agent/runs" '{"mode":"train","episodes":50,"pace":"max"}' | jq -r .id)
  url=http://127.0.0.1:$((port + 2))
  status=
  for _ in $(seq 120); do
    status=$(api GET "/v1/agents/$agent/runs/$run" | jq -r .status) || true
    [ "$status" = completed ] && break
    sleep 0.5
  done
  [ "$status" = completed ] || fail "cluster: run $run not completed after 60 s ($status)"
  got=$(episodes)
  [ "$got" = "50	50" ] || fail "cluster: episodes on r2 (total, items): $got, not 50 50"
  echo "verify: cluster: agent $agent trained through r1, its 50 episodes read on r2"
  pm pod rm -f -t 10 sanrl-verify-cluster >/dev/null
fi

# ---- the compose files' services, built the same way ----
# With Debian 12's podman-compose (1.0.3), given the same build options: it runs `podman build`
# for each service that has a `build:` (the layers are the cache's, so this rebuilds nothing)
# and tags it with the service's `image:`. It cannot start them: 1.0.3 does not read compose's
# `env_file: [{path, required}]` form ("TypeError: join() argument must be str, bytes or
# os.PathLike object, not 'dict'"). The services with only an image (postgres:15, nginx:1.27)
# need a registry, which this machine has not.
if [ "$compose" = 1 ]; then
  step "compose: build the services"
  command -v podman-compose >/dev/null 2>&1 \
    || DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends podman-compose
  cbuild="${build_args[*]}"
  [ "$SANRL_VERIFY_STORAGE" = overlay ] || cbuild+=" --storage-driver $SANRL_VERIFY_STORAGE"
  for f in compose.yaml compose.cluster.yaml; do
    echo "verify: podman-compose -f docker/$f build"
    (cd "$repo/docker" && timeout 3600 podman-compose --podman-build-args "$cbuild" -f "$f" build) \
      || fail "podman-compose -f docker/$f build"
  done
  pm image inspect --format '{{json .Config.Healthcheck}}' localhost/sanrl:latest | grep -q /v1/health \
    || fail "sanrl:latest has no HEALTHCHECK"
  [ "$(pm image inspect --format '{{.Id}}' localhost/sanrl:latest)" = "$(pm image inspect --format '{{.Id}}' "$image")" ] \
    && echo "verify: sanrl:latest (compose) is the image verified above" \
    || echo "verify: sanrl:latest (compose) differs from $image (a layer was not taken from the cache)"
fi

step ""
echo "verify: OK"
printf '  %s\n' "${timings[@]}"
echo "  total                              $(( $(date +%s) - t0 )) s"
if [ "$rm_images" = 1 ]; then
  cleanup
  pm secret rm sanrl_token >/dev/null 2>&1 || true
  pm rmi -f "$image" >/dev/null 2>&1 || true
  pm rmi -f localhost/sanrl:latest localhost/sanrl-verify-postgres:15 >/dev/null 2>&1 || true
  pm rmi -f docker.io/library/debian:12 docker.io/library/debian:12-slim >/dev/null 2>&1 || true
  pm image prune -f >/dev/null 2>&1 || true
  ba rm --all >/dev/null 2>&1 || true
  echo "verify: images removed"
fi
