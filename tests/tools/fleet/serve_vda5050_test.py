#!/usr/bin/python3
"""`platehand serve` with robot.yaml's fleet: block (and --vda5050-serial over its key): the
boot service as a VDA 5050 AGV on Debian's mosquitto,
driven by the python3-paho-mqtt master control of mqtt_peer_test.py, every message checked
against the official schemas. Its picks and drops run as the service's own one-step jobs
in the built-in simulated lab, through the station executor and the custody journal:

- an order that takes the plate from storage to the pipetting station and runs it there
  finishes, the plate is where the service's custody says, and the three jobs (pick,
  place, run) are in its API;
- an order to pick where custody has no plate is accepted by the order handling (the robot
  holds nothing) and refused by the service before anything moves: the pick FAILED with a
  pickError, not fatal;
- the state's battery and position are the base driver's reports (the simulated base's
  battery drains as it drives), as the service's status has them;
- the next hop (pipetting station -> sealer) finishes;
- SIGTERM: OFFLINE, exit 0.

usage: serve_vda5050_test.py PLATEHAND SCHEMA_DIR
"""
import json
import pathlib
import signal
import subprocess
import sys
import tempfile
import urllib.request

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent / "drivers" / "vda5050"))
import mqtt_peer_test as peer  # noqa: E402
import schema_peer  # noqa: E402


def main():
    platehand, schema_dir = sys.argv[1], sys.argv[2]
    work = pathlib.Path(tempfile.mkdtemp(prefix="serve-vda5050-"))
    broker = peer.Broker(work, peer.free_port())
    broker.start()
    master = peer.Master(broker.port, schema_peer.load_validators(schema_dir))
    http_port = peer.free_port()
    # The broker from robot.yaml's fleet: block, the serialNumber from the flag over it.
    robot_yaml = work / "robot.yaml"
    robot_yaml.write_text(f"fleet: {{broker: 'tcp://127.0.0.1:{broker.port}', serial_number: not-this-one, keepalive_s: 2}}\n")
    serve = subprocess.Popen([platehand, "serve", "--config", str(robot_yaml), "--listen", f"127.0.0.1:{http_port}",
                              "--state-dir", str(work / "state"), "--vda5050-serial", peer.SERIAL])
    passed = []

    def status():
        with urllib.request.urlopen(f"http://127.0.0.1:{http_port}/api/v1/status", timeout=10) as r:
            return json.loads(r.read())

    try:
        master.expect("serve ONLINE", peer.connection_is("ONLINE"), 60)
        master.expect("its factsheet", lambda t, b: t == "factsheet", 10)
        passed.append("serve is ONLINE with its factsheet")

        pick, drop = peer.station_action("pick", "a1", "P1"), peer.station_action("drop", "a2", "P1")
        run = peer.station_action("run", "a3", "P1")
        master.send("order", peer.order("o1", 0, [("storage", [pick], True), ("pipetting_station", [drop, run], True)]))
        master.expect("the pick running", peer.is_state(lambda s: peer.action_status(s, "a1") == "RUNNING"), 30)
        master.expect("P1 in R2", peer.is_state(lambda s: [l.get("loadId") for l in s["loads"]] == ["P1"]), 120)
        s = master.expect("the drop finished", peer.is_state(lambda s: peer.action_status(s, "a2") in ("FINISHED", "FAILED")), 120)
        assert peer.action_status(s, "a2") == "FINISHED", s
        s = master.expect("the run finished", peer.is_state(lambda s: peer.action_status(s, "a3") in ("FINISHED", "FAILED")), 120)
        assert peer.action_status(s, "a3") == "FINISHED", s
        assert s["loads"] == [] and s["lastNodeId"] == "pipetting_station", s
        st = status()
        assert st["custody"]["plate_at"] != "R2" and st["custody"]["plate_at"] != "storage", st["custody"]
        jobs = [j for j in st["recent_jobs"] if j["state"] == "done"]
        assert len(jobs) >= 3, st["recent_jobs"]
        ran = [x for x in st["recent_steps"] if x.get("action") == "run"]
        assert ran and ran[-1]["station"] == "pipetting_station", st["recent_steps"]
        assert st["fleet"]["connected"] and st["fleet"]["order_id"] == "o1", st["fleet"]
        passed.append(f"storage -> pipetting_station and its run there, through the executor: custody "
                      f"{st['custody']['plate_at']}, {len(jobs)} jobs done")
        # The state's battery and position are the base's own reports, as the service has them.
        base = st["base"]
        assert base["battery"] is not None and base["pose"] is not None, base
        charge = s["batteryState"]["batteryCharge"]
        assert 0 < charge < 87 and abs(charge - base["battery"]["charge_percent"]) < 0.5, (s["batteryState"], base)
        pos = s["agvPosition"]
        assert pos["positionInitialized"] and pos["mapId"] == "map", pos
        assert abs(pos["x"] * 1e3 - base["pose"]["x_mm"]) < 1 and abs(pos["y"] * 1e3 - base["pose"]["y_mm"]) < 1, (pos, base)
        assert abs(pos["deviationRange"] * 1e3 - base["pose"]["error_bound_mm"]) < 1e-6, (pos, base)
        passed.append(f"battery {charge:.3f} % and position ({pos['x']:.3f}, {pos['y']:.3f}) m from the base's driver")

        master.send("order", peer.order("o2", 0, [("storage", [peer.station_action("pick", "b1", "P9")], True)]))
        s = master.expect("the pick refused by the service",
                          peer.is_state(lambda s: peer.action_status(s, "b1") == "FAILED"), 30)
        err = [e for e in s["errors"] if e["errorType"] == "pickError"]
        assert err and err[-1]["errorLevel"] == "WARNING" and "refused by the service" in err[-1].get("errorDescription", ""), s
        passed.append("a pick where custody has no plate: refused before any motion, pickError")

        pick, drop = peer.station_action("pick", "c1", "P1"), peer.station_action("drop", "c2", "P1")
        master.send("order", peer.order("o3", 0, [("pipetting_station", [pick], True), ("plate_sealer", [drop], True)]))
        s = master.expect("the next hop", peer.is_state(lambda s: peer.action_status(s, "c2") in ("FINISHED", "FAILED")), 240)
        assert peer.action_status(s, "c2") == "FINISHED", s
        passed.append("pipetting_station -> plate_sealer")

        serve.send_signal(signal.SIGTERM)
        master.expect("OFFLINE", peer.connection_is("OFFLINE"), 30)
        assert serve.wait(60) == 0
        passed.append("SIGTERM: OFFLINE, exit 0")
    finally:
        if serve.poll() is None:
            serve.kill()
        master.client.loop_stop()
        broker.stop()
    for p in passed:
        print("ok:", p)
    for v in master.violations:
        print("VIOLATION:", v)
    print(f"serve_vda5050_test: {len(master.messages)} messages, {len(master.violations)} schema violations")
    return 1 if master.violations else 0


if __name__ == "__main__":
    sys.exit(main())
