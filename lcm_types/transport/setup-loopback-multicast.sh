#!/usr/bin/env bash
# Makes LCM's udpm multicast group 239.255.76.67 reachable on a machine whose only network is
# loopback (e.g. a CI container without a default route). Idempotent; run as root.
# It changes nothing when the group is already routable (e.g. through a default route: the
# project's URLs use ttl=0, so packets still never leave the machine).
set -euo pipefail
GROUP=239.255.76.67
if ip route get "$GROUP" >/dev/null 2>&1; then
    echo "setup-loopback-multicast: $GROUP already routable ($(ip route get "$GROUP" | head -n1 | xargs)); nothing to do"
    exit 0
fi
ip link set lo up
ip link set lo multicast on
ip route replace "$GROUP/32" dev lo
echo "setup-loopback-multicast: $GROUP routed through lo"
