#!/usr/bin/python3
"""`platehand fleet` on a real broker. Debian's mosquitto on a loopback port; two VDA 5050
robots (agv_wire_peer: platehand's AGV endpoint and order handling, a scripted
actuator); and `platehand fleet` as their master control. This script watches every
message on the broker (the master's orders included) and checks each against the
official schemas.

Case 1: two plates, both robots: every transfer done, exit 0, every hop to a processor
with its run action finished there, and no two robots ever run an action at one station
at once.
Case 2: three plates; robot r1 is killed while it holds a plate. Its last will fires, the
fleet takes it out: that transfer stays stranded with the plate reported in r1's gripper
(the plate's later hops are not sent), and r2 carries every other transfer. Exit 1.

usage: fleet_peer_test.py PLATEHAND AGV_WIRE_PEER SCHEMA_DIR
"""
import json
import pathlib
import signal
import subprocess
import sys
import tempfile
import threading
import time

import paho.mqtt.client as mqtt

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent / "drivers" / "vda5050"))
import schema_peer  # noqa: E402
from mqtt_peer_test import Broker, free_port  # noqa: E402

STEP_S = 0.8


class Watcher:
    """Every message on uagv/#, checked; the robots' running actions, for contention."""

    def __init__(self, port, validators):
        self.validators = validators
        self.violations, self.counts = [], {}
        self.orders = {}        # orderId -> (from, to)
        self.running = {}       # robot -> station of its running action (or None)
        self.contention = []
        self.holding = {}       # robot -> plate it holds by its last state
        self.runs_ordered = {}  # orderId -> the station of the run action it carries
        self.runs_finished = set()  # orderIds whose run action a robot reported FINISHED
        self.lock = threading.Lock()
        self.client = mqtt.Client(client_id="fleet-test-watcher", clean_session=True)
        self.client.on_connect = lambda c, u, f, rc: c.subscribe("uagv/#", qos=1)
        self.client.on_message = self.on_message
        self.client.connect("127.0.0.1", port, keepalive=5)
        self.client.loop_start()

    def on_message(self, client, userdata, msg):
        parts = msg.topic.split("/")
        if len(parts) != 5:
            self.violations.append(f"{msg.topic}: not interfaceName/v2/manufacturer/serial/subtopic")
            return
        robot, subtopic = parts[3], parts[4]
        try:
            body = json.loads(msg.payload)
        except ValueError as e:
            self.violations.append(f"{msg.topic}: not JSON: {e}")
            return
        validator = self.validators.get(subtopic)
        if validator is None:
            self.violations.append(f"{msg.topic}: no such subtopic")
            return
        with self.lock:
            self.counts[subtopic] = self.counts.get(subtopic, 0) + 1
            for v in schema_peer.violations_of(validator, body):
                self.violations.append(f"{msg.topic} #{body.get('headerId')}: {v}")
            if subtopic == "order":
                self.orders[body["orderId"]] = (body["nodes"][0]["nodeId"], body["nodes"][-1]["nodeId"])
                for n in body["nodes"]:
                    if any(a["actionType"] == "run" for a in n["actions"]):
                        self.runs_ordered[body["orderId"]] = n["nodeId"]
            elif subtopic == "state":
                self.on_state(robot, body)
            elif subtopic == "connection" and body["connectionState"] != "ONLINE":
                self.running[robot] = None  # gone: the fleet frees its stations, as it does

    def on_state(self, robot, s):
        station = None
        for a in s["actionStates"]:
            if a["actionId"] == s["orderId"] + ".run" and a["actionStatus"] == "FINISHED":
                self.runs_finished.add(s["orderId"])
            if a["actionStatus"] in ("RUNNING", "INITIALIZING") and s["orderId"] in self.orders:
                frm, to = self.orders[s["orderId"]]
                station = frm if a["actionId"].endswith(".pick") else to
        self.running[robot] = station
        held = [l.get("loadId") for l in s.get("loads", []) if l.get("loadId")]
        self.holding[robot] = held[0] if held else None
        if station is not None:
            for other, st in self.running.items():
                if other != robot and st == station:
                    self.contention.append(f"{robot} and {other} both at {station}")

    def stop(self):
        self.client.loop_stop()


def fleet(platehand, uri, plates, timeout=150):
    return subprocess.Popen([platehand, "fleet", "--broker", uri, "--robots", "r1,r2", "--plates", str(plates),
                             "--timeout", str(timeout), "--json"], stdout=subprocess.PIPE, text=True)


def main():
    platehand, agv_binary, schema_dir = sys.argv[1], sys.argv[2], sys.argv[3]
    validators = schema_peer.load_validators(schema_dir)
    work = tempfile.mkdtemp(prefix="fleet-")
    broker = Broker(work, free_port())
    broker.start()
    uri = f"tcp://127.0.0.1:{broker.port}"
    watcher = Watcher(broker.port, validators)
    stations = "storage,pipetting_station,plate_sealer,plate_reader,discard"  # the built-in lab's
    agvs = {r: subprocess.Popen([agv_binary, uri, r, str(STEP_S), "2", stations]) for r in ("r1", "r2")}
    failures = []
    try:
        # Case 1.
        out, _ = fleet(platehand, uri, 2).communicate(timeout=200)
        result = json.loads(out)
        s = result["summary"]
        if not (s["done"] == s["transfers"] == 8 and s["failed"] == 0 and s["stranded"] == 0):
            failures.append(f"case 1: {s}")
        by = {t["robot"] for t in result["transfers"]}
        if by != {"r1", "r2"}:
            failures.append(f"case 1: both robots should have worked, got {by}")
        # Every hop to a processor carried a run there, and each was FINISHED before the
        # plate's next hop was ordered.
        processors = {"pipetting_station", "plate_sealer", "plate_reader"}
        for t in result["transfers"]:
            if t["run"] != (t["to"] in processors):
                failures.append(f"case 1: transfer {t['id']} to {t['to']}: run {t['run']}")
            elif t["run"] and (watcher.runs_ordered.get(t["order"]) != t["to"] or t["order"] not in watcher.runs_finished):
                failures.append(f"case 1: transfer {t['id']}: no run at {t['to']} ordered and finished")
        runs = sum(1 for t in result["transfers"] if t["run"])
        print(f"case 1: {s['done']}/{s['transfers']} done in {s['elapsed_s']:.1f} s by {sorted(by)}, {runs} runs finished")

        # Case 2: kill r1 once it holds a plate.
        proc = fleet(platehand, uri, 3)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not watcher.holding.get("r1"):
            time.sleep(0.02)
        held = watcher.holding.get("r1")
        if not held:
            failures.append("case 2: r1 never held a plate")
        agvs["r1"].send_signal(signal.SIGKILL)
        agvs["r1"].wait(10)
        out, _ = proc.communicate(timeout=200)
        result = json.loads(out)
        s = result["summary"]
        stranded = [t for t in result["transfers"] if t["phase"] == "stranded"]
        if proc.returncode != 1:
            failures.append(f"case 2: exit {proc.returncode}, expected 1 (a plate stranded)")
        if len(stranded) != 1 or stranded[0]["robot"] != "r1" or stranded[0]["plate"] != held or \
                "held by lost robot r1" not in stranded[0]["detail"]:
            failures.append(f"case 2: expected one transfer stranded with {held} in r1, got {stranded}")
        later = [t for t in result["transfers"] if t["plate"] == held and t["phase"] not in ("done", "stranded")]
        if any(t["phase"] != "failed" for t in later):
            failures.append(f"case 2: the stranded plate's later hops should fail, got {later}")
        others = [t for t in result["transfers"] if t["plate"] != held]
        if any(t["phase"] != "done" for t in others):
            failures.append(f"case 2: every other plate's transfers should be done: {others}")
        r1 = next(r for r in result["robots"] if r["id"] == "r1")
        if r1["link"] != "lost" or r1["load"] != held:
            failures.append(f"case 2: r1 should be lost holding {held}: {r1}")
        print(f"case 2: {s['done']} done, {s['stranded']} stranded ({held} in r1), {s['failed']} not sent after it, "
              f"{s['elapsed_s']:.1f} s")
    finally:
        for p in agvs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
        watcher.stop()
        broker.stop()
    failures += [f"schema: {v}" for v in watcher.violations]
    failures += [f"contention: {c}" for c in watcher.contention]
    print(f"fleet_peer_test: {sum(watcher.counts.values())} messages "
          f"({', '.join(f'{k} {v}' for k, v in sorted(watcher.counts.items()))}), {len(watcher.violations)} schema violations, "
          f"{len(watcher.contention)} station contentions")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
