#!/usr/bin/python3
"""VDA 5050 over a real broker. Debian's mosquitto on a loopback port with a config of
this test's own; platehand's AGV endpoint (agv_wire_peer: the real endpoint and order
state machine, a scripted actuator); and this script as the master control, written on
Debian's python3-paho-mqtt from the standard's text, checking every message the AGV
publishes against the official 2.0.0 schemas as it arrives.

It sends orders, a malformed one, refused ones, pause, cancel and requests; kills the AGV
(its last will must say CONNECTIONBROKEN), restarts it, restarts the broker (the AGV must
reconnect and resend), and stops it (OFFLINE). Any schema violation fails the test.

usage: mqtt_peer_test.py AGV_WIRE_PEER SCHEMA_DIR
"""
import json
import os
import pathlib
import queue
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import paho.mqtt.client as mqtt

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import schema_peer  # noqa: E402

SERIAL = "r1"
PREFIX = f"uagv/v2/platehand/{SERIAL}/"
STEP_S = 1.5


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Broker:
    def __init__(self, workdir, port):
        self.port = port
        self.conf = pathlib.Path(workdir) / "mosquitto.conf"
        self.conf.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\npersistence false\nlog_type error\n")
        self.proc = None

    def start(self):
        self.proc = subprocess.Popen(["mosquitto", "-c", str(self.conf)])
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=0.5).close()
                return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError(f"mosquitto did not listen on {self.port}")

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)


class Master:
    """A master control's view: every message on the AGV's topics, each checked."""

    def __init__(self, port, validators):
        self.validators = validators
        self.messages = []  # (subtopic, payload dict)
        self.violations = []
        self.arrived = queue.Queue()
        self.header_ids = {}
        self.lock = threading.Lock()
        self.client = mqtt.Client(client_id="platehand-test-master", clean_session=True)
        self.client.on_connect = lambda c, u, f, rc: c.subscribe(PREFIX + "#", qos=1)
        self.client.on_message = self._on_message
        self.client.reconnect_delay_set(min_delay=1, max_delay=2)
        self.client.connect("127.0.0.1", port, keepalive=5)
        self.client.loop_start()

    def _on_message(self, client, userdata, msg):
        subtopic = msg.topic[len(PREFIX):]
        if subtopic in ("order", "instantActions"):
            return  # our own
        try:
            body = json.loads(msg.payload)
        except ValueError as e:
            self.violations.append(f"{subtopic}: not JSON: {e}")
            return
        validator = self.validators.get(subtopic)
        if validator is None:
            self.violations.append(f"{msg.topic}: no such VDA 5050 subtopic")
        else:
            for v in schema_peer.violations_of(validator, body):
                self.violations.append(f"{subtopic} #{body.get('headerId')}: {v}")
        with self.lock:
            self.messages.append((subtopic, body))
        self.arrived.put((subtopic, body, msg.retain))

    def send(self, subtopic, body):
        hid = self.header_ids.get(subtopic, 0)
        self.header_ids[subtopic] = hid + 1
        msg = {"headerId": hid, "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S.00Z", time.gmtime()), "version": "2.0.0",
               "manufacturer": "platehand", "serialNumber": SERIAL}
        msg.update(body)
        self.client.publish(PREFIX + subtopic, json.dumps(msg), qos=0)

    def send_raw(self, subtopic, payload):
        self.client.publish(PREFIX + subtopic, payload, qos=0)

    def instant(self, action_type, action_id):
        self.send("instantActions", {"actions": [{"actionType": action_type, "actionId": action_id, "blockingType": "HARD"}]})

    def expect(self, what, predicate, timeout=8.0):
        """The first message after now for which predicate(subtopic, body) holds."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                subtopic, body, retain = self.arrived.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                break
            if predicate(subtopic, body):
                return body
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def drain(self):
        while not self.arrived.empty():
            self.arrived.get_nowait()


def station_action(kind, action_id, plate):
    return {"actionType": kind, "actionId": action_id, "blockingType": "HARD",
            "actionParameters": [{"key": "loadId", "value": plate}, {"key": "loadType", "value": "microplate"}]}


def order(order_id, update, nodes):
    """nodes: [(station, [actions], released)] from sequenceId 0, joined by edges."""
    out = {"orderId": order_id, "orderUpdateId": update, "nodes": [], "edges": []}
    for i, (station, actions, released) in enumerate(nodes):
        out["nodes"].append({"nodeId": station, "sequenceId": 2 * i, "released": released, "actions": actions})
        if i + 1 < len(nodes):
            nxt = nodes[i + 1]
            out["edges"].append({"edgeId": f"{station}-{nxt[0]}", "sequenceId": 2 * i + 1, "released": released and nxt[2],
                                 "startNodeId": station, "endNodeId": nxt[0], "actions": []})
    return out


def is_state(pred):
    return lambda t, b: t == "state" and pred(b)


def action_status(state, action_id):
    for a in state["actionStates"]:
        if a["actionId"] == action_id:
            return a["actionStatus"]
    return None


def error_types(state):
    return {e["errorType"] for e in state["errors"]}


def connection_is(value):
    return lambda t, b: t == "connection" and b["connectionState"] == value


def main():
    agv_binary, schema_dir = sys.argv[1], sys.argv[2]
    validators = schema_peer.load_validators(schema_dir)
    work = tempfile.mkdtemp(prefix="vda5050-")
    broker = Broker(work, free_port())
    broker.start()
    master = Master(broker.port, validators)
    uri = f"tcp://127.0.0.1:{broker.port}"
    start_agv = lambda: subprocess.Popen([agv_binary, uri, SERIAL, str(STEP_S), "2"])  # noqa: E731
    agv = start_agv()
    passed = []
    try:
        master.expect("connection ONLINE", connection_is("ONLINE"), 15)
        master.expect("the first factsheet", lambda t, b: t == "factsheet", 5)
        master.expect("the first state", is_state(lambda s: s["orderId"] == ""), 5)
        passed.append("ONLINE, factsheet and state on connecting")

        master.instant("factsheetRequest", "f1")
        fs = master.expect("a factsheet on request", lambda t, b: t == "factsheet")
        assert {a["actionType"] for a in fs["protocolFeatures"]["agvActions"]} >= {"pick", "drop", "cancelOrder"}, fs
        master.instant("stateRequest", "s1")
        master.expect("stateRequest FINISHED", is_state(lambda s: action_status(s, "s1") == "FINISHED"))
        passed.append("factsheetRequest, stateRequest")

        master.send_raw("order", "{this is not json")
        master.expect("validationError for bad JSON", is_state(lambda s: "validationError" in error_types(s)))
        wrong = order("ox", 0, [("pipetting", [], True)])
        wrong.update({"headerId": 99, "timestamp": "2026-12-24T10:00:00.00Z", "version": "2.0.0",
                      "manufacturer": "platehand", "serialNumber": "r2"})
        master.send_raw("order", json.dumps(wrong))
        master.expect("validationError naming the serialNumber", is_state(lambda s: any(
            e["errorType"] == "validationError" and "serialNumber" in e.get("errorDescription", "") for e in s["errors"])))
        master.send("order", order("o0", 0, [("centrifuge", [station_action("pick", "x1", "P0")], True)]))
        s = master.expect("orderError for an unknown station", is_state(lambda s: "orderError" in error_types(s)))
        assert action_status(s, "x1") is None and s["orderId"] == "", s
        master.send("order", order("o0", 0, [("sealer", [station_action("drop", "x2", "P0")], True)]))
        master.expect("orderError for a drop with no load", is_state(lambda s: any(
            e["errorType"] == "orderError" and {"referenceKey": "actionId", "referenceValue": "x2"} in e["errorReferences"]
            for e in s["errors"])))
        passed.append("malformed, foreign and refused orders: validationError, orderError, no motion")

        master.send("order", order("o1", 0, [("pipetting", [station_action("pick", "a1", "P1")], True),
                                             ("sealer", [station_action("drop", "a2", "P1")], True)]))
        s = master.expect("the pick running", is_state(lambda s: action_status(s, "a1") == "RUNNING"))
        assert not (error_types(s) & {"orderError", "validationError"}), "an accepted order clears the rejections' warnings"
        master.expect("P1 in R2 after the pick", is_state(lambda s: [l.get("loadId") for l in s["loads"]] == ["P1"]))
        s = master.expect("the order finished", is_state(lambda s: action_status(s, "a2") == "FINISHED"))
        assert s["loads"] == [] and s["nodeStates"] == [] and s["lastNodeId"] == "sealer", s
        passed.append("an order's pick and drop run to FINISHED, loads follow custody")

        master.send("order", order("o2", 0, [("sealer", [station_action("pick", "b1", "P2")], True),
                                             ("reader", [station_action("drop", "b2", "P2")], True)]))
        master.instant("startPause", "p1")
        master.expect("paused", is_state(lambda s: s.get("paused") is True))
        master.expect("the pick ends under pause", is_state(lambda s: action_status(s, "b1") == "FINISHED"))
        time.sleep(2 * STEP_S)
        master.instant("stateRequest", "s2")
        s = master.expect("a state while paused", is_state(lambda s: action_status(s, "s2") == "FINISHED"))
        assert action_status(s, "b2") == "WAITING", "no action starts while paused"
        master.instant("stopPause", "p2")
        master.expect("the drop after stopPause", is_state(lambda s: action_status(s, "b2") == "FINISHED"))
        passed.append("startPause holds the next action, stopPause resumes")

        master.send("order", order("o3", 0, [("pipetting", [station_action("pick", "c1", "P3")], True),
                                             ("reader", [station_action("drop", "c2", "P3")], True)]))
        master.expect("the pick running", is_state(lambda s: action_status(s, "c1") == "RUNNING"))
        master.instant("cancelOrder", "k1")
        s = master.expect("the cancel finished", is_state(lambda s: action_status(s, "k1") == "FINISHED"))
        assert action_status(s, "c1") == "FAILED" and action_status(s, "c2") == "FAILED" and s["nodeStates"] == [], s
        master.instant("cancelOrder", "k2")
        master.expect("noOrderToCancel", is_state(lambda s: "noOrderToCancel" in error_types(s)))
        passed.append("cancelOrder stops the running pick, fails the rest; a second cancel has no order")

        master.send("order", order("o4", 3, [("pipetting", [], True)]))
        master.expect("o4 taken", is_state(lambda s: s["orderId"] == "o4"))
        master.send("order", order("o4", 2, [("pipetting", [], True)]))
        master.expect("orderUpdateError", is_state(lambda s: "orderUpdateError" in error_types(s)))
        passed.append("a lower orderUpdateId: orderUpdateError")

        master.drain()
        agv.send_signal(signal.SIGKILL)
        agv.wait(10)
        master.expect("the last will, CONNECTIONBROKEN", connection_is("CONNECTIONBROKEN"), 10)
        agv = start_agv()
        master.expect("ONLINE again", connection_is("ONLINE"), 15)
        passed.append("a killed AGV's last will fires; a restarted one is ONLINE")

        master.drain()
        broker.stop()
        broker.start()
        master.expect("ONLINE after the broker's restart", connection_is("ONLINE"), 20)
        master.expect("the state resent", lambda t, b: t == "state", 5)
        passed.append("a restarted broker: the AGV reconnects and resends")

        agv.send_signal(signal.SIGTERM)
        master.expect("OFFLINE on an orderly stop", connection_is("OFFLINE"), 10)
        assert agv.wait(10) == 0
        passed.append("SIGTERM: OFFLINE, exit 0")
    finally:
        if agv.poll() is None:
            agv.kill()
        master.client.loop_stop()
        broker.stop()
    counts = {}
    for subtopic, _ in master.messages:
        counts[subtopic] = counts.get(subtopic, 0) + 1
    for p in passed:
        print("ok:", p)
    for v in master.violations:
        print("VIOLATION:", v)
    print(f"mqtt_peer_test: {len(master.messages)} messages ({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))}), "
          f"{len(master.violations)} schema violations")
    return 1 if master.violations else 0


if __name__ == "__main__":
    sys.exit(main())
