#!/bin/bash
# Runs inside the qemu guest that tools/vcan-guest boots, chrooted into the host's
# filesystem (read-only over 9p; scratch files go to $PLATEHAND_GUEST_SCRATCH, a tmpfs
# of the guest's own). The guest kernel has PF_CAN
# and vcan0. Every check prints "CHECK <name>: ok" or "CHECK <name>: FAIL ..."; the last
# line is the verdict tools/vcan-guest looks for.
#   usage: vcan_guest_checks.sh BUILD_DIR
set -u
build="$1"
bin="$build/bin/platehand"
bus="socketcan:vcan0"
failures=0
wait_for() {  # wait_for FILE TEXT: a started process is ready (TCG makes start-up take seconds)
  for _ in $(seq 1 600); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  return 1
}
check() {  # check NAME CONDITION_STATUS [DETAIL]
  if [ "$2" -eq 0 ]; then echo "CHECK $1: ok"; else echo "CHECK $1: FAIL ${3:-}"; failures=$((failures + 1)); fi
}
t="${PLATEHAND_GUEST_SCRATCH:-/tmp/guest}"
mkdir -p "$t"

# 1. SocketCanBus unit tests against the kernel's CAN stack.
PLATEHAND_VCAN=vcan0 "$build/tests/socketcan_guest_test" --gtest_brief=1 > "$t/gtest.log" 2>&1
check socketcan_guest_test $? "$(tail -n 15 "$t/gtest.log")"

# 2. Our drivers against the simulated devices over vcan0, with candump recording the wire.
candump -L vcan0 > "$t/candump.log" 2>/dev/null &
dump_pid=$!
sleep 0.5
"$bin" sim can-device --bus "$bus" --object-mm 85.48 --seconds 120 2> "$t/device.log" &
device_pid=$!
wait_for "$t/device.log" serving
"$bin" ft --bus "$bus" --seconds 2 --json --record "$t/ours.log" > "$t/ft.json" 2> "$t/ft.err"
rc=$?
samples=$(sed -n 's/ *"samples": \([0-9]*\).*/\1/p' "$t/ft.json")
check ft_streams_over_vcan "$([ $rc -eq 0 ] && [ "${samples:-0}" -gt 500 ]; echo $?)" "rc $rc samples ${samples:-none}: $(cat "$t/ft.err")"
grep -q '"fz_n": 1.0' "$t/ft.json" || grep -q '"fz_n": 1.1' "$t/ft.json"
check ft_reads_the_preload $? "$(grep fz_n "$t/ft.json")"
"$bin" gripper --bus "$bus" --node 1 --close --force 20 --json > "$t/grip.json" 2> "$t/grip.err"
rc=$?
grep -q '"outcome": "gripped"' "$t/grip.json"
check gripper_grips_over_vcan "$([ $rc -eq 0 ] && grep -q '"outcome": "gripped"' "$t/grip.json"; echo $?)" "rc $rc: $(cat "$t/grip.json" "$t/grip.err")"
# A sensor with other response ids never answers through our filter: must fail, not hang.
timeout 20 "$bin" ft --bus "$bus" --ids 0x64,0x05,0x06 --seconds 1 > "$t/wrong.out" 2> "$t/wrong.err"
check ft_wrong_ids_fail "$([ $? -eq 1 ]; echo $?)" "$(cat "$t/wrong.err")"
sleep 0.5
kill "$dump_pid" 2>/dev/null
wait "$dump_pid" 2>/dev/null
# What candump saw us send, byte for byte (RFT: rate 1000 Hz, start; CANopen: NMT, SDO, RPDO).
# RPDO1 frames are matched on their controlword (the target position follows it).
for frame in '064#0F08000000000000$' '064#0B00000000000000$' '064#0C00000000000000$' '000#8001$' '000#0101$' \
             '601#2F60600001000000$' '601#2B17100032000000$' '201#0600' '201#0700' '201#0F00' '201#3F00'; do
  grep -q " vcan0 $frame" "$t/candump.log"
  check "candump_saw_${frame%\$}" $? "$(wc -l < "$t/candump.log") frames recorded"
done
# Our candump-format reader takes candump's own file.
lines=$(grep -c . "$t/candump.log")
read_back=$("$bin" can dump --bus "log:$t/candump.log:fast" --json 2>/dev/null | grep -c .)
check can_dump_reads_candump_log "$([ "$lines" -gt 100 ] && [ "$lines" -eq "$read_back" ]; echo $?)" "$read_back of $lines"

# 3. canplayer replays logs into our receive path: our own recording, then a 1000-frame burst.
ours=$(grep -c . "$t/ours.log")
"$bin" can dump --bus "$bus" --count "$ours" --seconds 30 --json > "$t/replayed.json" 2> "$t/replayed.err" &
replay_pid=$!
wait_for "$t/replayed.err" listening
canplayer -I "$t/ours.log" vcan0=vcan0
wait "$replay_pid"
got=$(grep -c . "$t/replayed.json")
check canplayer_replays_our_log "$([ "$ours" -gt 100 ] && [ "$got" -eq "$ours" ]; echo $?)" "$got of $ours"
# 1000 frames 20 us apart: 20 ms of wire time, faster than the reader drains it while it
# prints, so the socket buffer (SO_RCVBUFFORCE past rmem_max) has to hold the burst.
awk 'BEGIN { for (i = 0; i < 1000; i++) printf("(1000.%06d) vcan0 3%02X#%016X\n", i * 20, i % 64, i) }' > "$t/burst.log"
"$bin" can dump --bus "$bus" --count 1000 --seconds 30 --json > "$t/burst.json" 2> "$t/burst.err" &
burst_pid=$!
wait_for "$t/burst.err" listening
canplayer -I "$t/burst.log" vcan0=vcan0 2> "$t/canplayer.err"
wait "$burst_pid"
got=$(grep -c . "$t/burst.json")
grep -q 'kernel drops 0,' "$t/burst.err"
check burst_of_1000_without_kernel_drops "$([ "$got" -eq 1000 ] && grep -q 'kernel drops 0,' "$t/burst.err"; echo $?)" "$got frames; $(cat "$t/burst.err" "$t/canplayer.err")"

# 4. A missing interface is exit 3 and named.
"$bin" ft --bus socketcan:can9 > /dev/null 2> "$t/missing.err"
rc=$?
check missing_interface_exit_3 "$([ $rc -eq 3 ] && grep -q "can9" "$t/missing.err"; echo $?)" "rc $rc: $(cat "$t/missing.err")"

kill "$device_pid" 2>/dev/null
wait "$device_pid" 2>/dev/null
if [ "$failures" -eq 0 ]; then echo "PLATEHAND-GUEST-VERDICT: PASS"; else echo "PLATEHAND-GUEST-VERDICT: FAIL ($failures checks)"; fi
