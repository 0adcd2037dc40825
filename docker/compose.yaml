# sanrld with its database on a named volume, reachable from this machine only.
#   printf '%s' "$(openssl rand -hex 32)" > docker/sanrl_token && chmod 0644 docker/sanrl_token
#   cp docker/sanrld.env.example docker/sanrld.env      # optional
#   docker compose -f docker/compose.yaml up -d --build
# Paths below are relative to this file's folder (docker/). The token file is bind-mounted
# as it is on the host, so it must be readable by the container's user (uid 10001).
name: sanrl

services:
  sanrld:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: sanrl:latest
    restart: unless-stopped
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - sanrl-data:/var/lib/sanrl
    env_file:
      - path: ./sanrld.env
        required: false
    secrets:
      - sanrl_token
    healthcheck:
      # bash's /dev/tcp: no HTTP client in the image (see the Dockerfile).
      test:
        - CMD
        - bash
        - -c
        - >-
          exec 3<>/dev/tcp/127.0.0.1/8080 &&
          printf 'GET /v1/health HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n' >&3 &&
          timeout 4 head -n 1 <&3 | grep -q '^HTTP/1\.[01] 200'
      interval: 30s
      timeout: 5s
      start_period: 10s
      retries: 3

  # The simulator served as a rosbridge robot, for trying robot worlds without hardware:
  #   docker compose -f docker/compose.yaml --profile simbot up -d
  # then give an agent the world {"kind":"robot","url":"ws://simbot:9090"}.
  simbot:
    image: sanrl:latest
    profiles: [simbot]
    restart: unless-stopped
    entrypoint: ["/usr/local/bin/sanrl-simbot"]
    command: ["--address", "0.0.0.0", "--port", "9090", "--map", "paper"]
    healthcheck:
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/9090"]
      interval: 30s
      timeout: 5s
      retries: 3

volumes:
  sanrl-data:

secrets:
  sanrl_token:
    file: ./sanrl_token
