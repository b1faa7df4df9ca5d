#!/bin/sh
# Runs a command in a fresh network namespace that has only a loopback with a multicast
# route: udp: CAN buses and python-can peers then talk to each other and to nothing else.
# Usage: unshare -n tests/tools/in_netns.sh COMMAND...  (root, or unshare -rn)
set -e
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
exec "$@"
