#!/usr/bin/env bash
# Stream clients that complete the WebSocket handshake and never read again (one at a time:
# the next connects when sanrld closes one), beside a max-pace training run (restarted when it
# ends) and one client that reads, bounded in time: bench/soak.sh without its REST load and
# with one reading client. It samples sanrld's RSS every 10 s (every second while a stalled
# client is open), times each close from the moment its socket stopped taking data (it must be
# within 1.25 times the stream timeout), and makes the soak's other checks.
#   bash bench/stalled_client.sh [MINUTES, default 10] [build dir, default build/release]
exec bash "$(dirname "$0")/soak.sh" "${1:-10}" --build "${2:-build/release}" --rate 0 --clients 1
