#!/usr/bin/python3
"""`platehand eval fleet-load` on Debian's mosquitto (a loopback port, a config of its own):
20 simulated robots at 1 Hz for 10 s against `platehand fleet` in its own process. The
report must show the robots' state arriving at about 20 messages a second, the master
busy with the batch, and its share of a core; the eval's own exit says whether that share
is under the issue's 5 % (it measures CPU time, which a loaded machine does not inflate).

usage: fleet_load_test.py PLATEHAND
"""
import json
import pathlib
import subprocess
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent / "drivers" / "vda5050"))
from mqtt_peer_test import Broker, free_port  # noqa: E402


def main():
    platehand = sys.argv[1]
    broker = Broker(tempfile.mkdtemp(prefix="fleet-load-"), free_port())
    broker.start()
    try:
        p = subprocess.run([platehand, "eval", "fleet-load", "--broker", f"tcp://127.0.0.1:{broker.port}", "--robots", "20",
                            "--seconds", "10", "--json"], capture_output=True, text=True, timeout=120)
    finally:
        broker.stop()
    failures = []
    try:
        r = json.loads(p.stdout)
    except ValueError:
        print("FAIL: no JSON report; exit", p.returncode, p.stderr)
        return 1
    if p.returncode != 0:
        failures.append(f"exit {p.returncode}: the master's share {r.get('master_core_share')} is over the bound")
    if not 15 <= r["robot_messages_per_s"] <= 40:
        failures.append(f"20 robots at 1 Hz should publish about 20 messages/s, got {r['robot_messages_per_s']:.1f}")
    s = r["master_summary"] or {}
    if s.get("transfers") != 48 or s.get("broker_connects") != 1 or s.get("malformed_messages") != 0:
        failures.append(f"the master's summary: {s}")
    print(f"fleet-load: 20 robots, {r['robot_messages_per_s']:.1f} messages/s over {r['window_s']:.1f} s; "
          f"master {100 * r['master_core_share']:.2f} % of a core (bound 5 %), robots {100 * r['robots_core_share']:.2f} %")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
