#!/usr/bin/env bash
# Run a command inside a private network namespace whose only interface is loopback, with multicast
# routed to it: LCM (udpm://239.255.76.67:7667?ttl=0) and the udp CAN bus can never leave this box.
set -euo pipefail
if [ "${TAO_IN_NETNS:-0}" = "1" ]; then exec "$@"; fi
# As root, a plain network namespace keeps the capabilities the real-time processes ask for (SCHED_FIFO,
# mlockall); otherwise (or where root may not create one, e.g. a container without CAP_SYS_ADMIN) a user
# namespace (-r) makes the caller root in it, without those.
userns="-r"
if [ "$(id -u)" = "0" ] && unshare -n true 2>/dev/null; then userns=""; fi
exec unshare $userns -n bash -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && TAO_IN_NETNS=1 exec "$@"' netns "$@"
