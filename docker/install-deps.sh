#!/usr/bin/env bash
# The one place that installs sanrl's Debian 12 packages: the README's commands,
# .ci/run and the Dockerfile's build stage all call this script.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libboost1.81-dev libboost-url1.81-dev libboost-program-options1.81-dev
  nlohmann-json3-dev libeigen3-dev libsqlite3-dev sqlite3
  libgtest-dev libgmock-dev libbenchmark-dev
  libpq-dev python3-yaml
)
# The PostgreSQL store's tests start a real PostgreSQL 15 server (tests/support/postgres.sh);
# the image's build stage (SANRL_NO_BROWSER=1, no tests) needs only libpq.
if [ "${SANRL_NO_BROWSER:-0}" != 1 ]; then
  packages+=(postgresql-15)
  packages+=(prometheus)  # its promtool lints /metrics (tests/api/metrics_test.cpp)
  # The fuzz preset's libFuzzer harnesses (fuzz/): Debian's clang 16, libFuzzer, and the
  # sanitizers' runtimes (compiler-rt, which clang-16 alone does not install).
  packages+=(clang-16 libfuzzer-16-dev libclang-rt-16-dev)
  packages+=(wrk iproute2)  # the soak's REST load and its `ss` on the stalled client (bench/soak.sh, soak.* tests)
fi
# Node.js and npm build the dashboard (web/) and run the roslibjs test (tests/roslib), from
# Debian unless some node/npm is already here. Chromium runs the dashboard's browser tests
# (tests/web); SANRL_NO_BROWSER=1 skips it (the Dockerfile's build stage runs no tests).
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)
if [ "${SANRL_NO_BROWSER:-0}" != 1 ]; then
  packages+=(chromium)
fi

if [ "$(id -u)" -ne 0 ]; then
  exec sudo "$0" "$@"
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
