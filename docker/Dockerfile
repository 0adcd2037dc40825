# syntax=docker/dockerfile:1
# sanrld in a container. Build from the repository root:
#   docker build -f docker/Dockerfile -t sanrl .
# or use docker/compose.yaml (docker compose -f docker/compose.yaml up -d). Behind a
# TLS-inspecting proxy add --secret id=host_ca,src=/etc/ssl/certs/ca-certificates.crt (below).
# Without Docker: bash docker/verify.sh (buildah and podman; it also runs and checks the image).

# ---- build: the same dependency script as CI and the README, then a Release build ----
# (the dashboard's bundle is built with npm here and embedded in sanrld)
FROM debian:12 AS build
WORKDIR /src
# The dependency layer only changes with the script.
COPY docker/install-deps.sh docker/install-deps.sh
RUN SANRL_NO_BROWSER=1 bash docker/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# The optional build secret host_ca: a CA bundle for `npm ci` (run by the build) behind a
# TLS-inspecting proxy, e.g. --secret id=host_ca,src=/etc/ssl/certs/ca-certificates.crt
# (docker/verify.sh passes it). Mounted for this step only, so it is in no layer; without it
# npm uses the image's own CAs.
RUN --mount=type=cache,target=/root/.cache/ccache \
    --mount=type=secret,id=host_ca,required=false \
    if [ -s /run/secrets/host_ca ]; then \
      export NODE_EXTRA_CA_CERTS=/run/secrets/host_ca npm_config_cafile=/run/secrets/host_ca; \
    fi \
 && cmake --preset release -DSANRL_BUILD_TESTS=OFF -DSANRL_BUILD_BENCHMARKS=OFF \
 && cmake --build --preset release --target sanrld sanrl sanrl-simbot \
 && install -D -m 0755 -s build/release/server/sanrld /out/sanrld \
 && install -D -m 0755 -s build/release/cli/sanrl /out/sanrl \
 && install -D -m 0755 -s build/release/robot_bridge/sanrl-simbot /out/sanrl-simbot

# ---- runtime: the shared libraries the binaries link, nothing else ----
FROM debian:12-slim AS runtime
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      libsqlite3-0 libpq5 libboost-program-options1.81.0 libboost-url1.81.0 libstdc++6 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/sanrl --no-create-home \
      --shell /usr/sbin/nologin sanrl \
 && install -d -o sanrl -g sanrl -m 0750 /var/lib/sanrl
COPY --from=build /out/sanrld /out/sanrl /out/sanrl-simbot /usr/local/bin/
# Fails the build if a shared library is missing from the list above.
RUN ! ldd /usr/local/bin/sanrld /usr/local/bin/sanrl /usr/local/bin/sanrl-simbot | grep 'not found'

USER sanrl
WORKDIR /var/lib/sanrl
# Declared after the directory is owned by sanrl, so a new named volume starts owned by it.
VOLUME /var/lib/sanrl
EXPOSE 8080

# Optional settings (docker/sanrld.env.example): each becomes a flag only when it is set.
ENV SANRL_LOG_LEVEL="" SANRL_THREADS=""

# The health check uses bash's /dev/tcp: bash, coreutils (timeout, head) and grep are
# Essential packages, present in every Debian image, so no HTTP client is installed for it.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /v1/health HTTP/1.1\\r\\nHost: localhost\\r\\nConnection: close\\r\\n\\r\\n' >&3 && timeout 4 head -n 1 <&3 | grep -q '^HTTP/1\\.[01] 200'"]

# The token file is passed only when the secret is there, so the image runs with or
# without one; "$@" is the CMD (or the arguments given to `docker run`).
ENTRYPOINT ["/bin/sh", "-c", "[ -f /run/secrets/sanrl_token ] && set -- \"$@\" --token-file /run/secrets/sanrl_token; [ -n \"$SANRL_LOG_LEVEL\" ] && set -- \"$@\" --log-level \"$SANRL_LOG_LEVEL\"; [ -n \"$SANRL_THREADS\" ] && set -- \"$@\" --threads \"$SANRL_THREADS\"; exec /usr/local/bin/sanrld \"$@\"", "sanrld"]
CMD ["--db", "/var/lib/sanrl/sanrl.db", "--listen", "0.0.0.0:8080"]
