#!/usr/bin/python3
"""End-to-end hardware-in-the-loop tests, run by CTest inside a network namespace of their own
(tests/tools/in_netns.sh: loopback with a multicast route, so the udp: CAN bus works and the
EGM ports never clash between cases): `platehand hil` serves the simulated world on every wire,
`platehand run` drives it from another process over loopback on the real clock, and the HIL
referee scores the placement.

usage: hil_test.py PLATEHAND SOURCE_DIR WORKDIR CASE
  e2e        one pick, one place: completes, the placement scores 1 by the referee
  recover    the same with faults the controller rides through, each checked for its recovery: a
             CAN bus-off mid-touch (the touch again), R2's EGM packets dropped mid-move (the move
             again), a camera freeze at the sealer's marker view (a marker search), the sealer
             moved between visits (found by the touches): completes, scores 1
  mir_abort  the MiR aborts the drive to the sealer with R2 holding the plate: a safe stop naming
             the MiR's reason, R2 keeps the plate
  ft_stop    the F/T stream stops for good mid-touch: a safe stop naming the stale stream
  gripper    R2's Compute Box stops answering before the place: R2, watching its gripper each cycle while
             it carries the plate, stops (or the release is not taken for done), a safe stop names the
             gripper's timeout, R2 keeps the plate
  kill       platehand hil killed (SIGKILL) mid-touch: the controller stops safely, naming the lost
             stream or device; the trace gives the loop times
  holding    one platehand hil throughout: `serve` runs a job that the MiR aborts with R2 holding the
             plate; then serve restarted, reloaded (SIGHUP) and reset, and a new `platehand run` (whose
             custody, the lab file, says storage) against the same world: the plate is never released
             (the referee records no release), and the run refuses naming the gripper's grip and the
             custody
"""
import atexit
import json
import os
import re
import signal
import subprocess
import sys
import time

PLATEHAND, SOURCE, WORK, CASE = sys.argv[1:5]
os.makedirs(WORK, exist_ok=True)


STARTED = []  # every process this case started: a failing case leaves none behind


def kill_started():
    for p in STARTED:
        if p.poll() is None:
            p.kill()


# Also when a case dies of an exception rather than fail(): a leftover process would hold
# its ports and take CPU from every test after it.
atexit.register(kill_started)


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    kill_started()
    sys.exit(1)


def short_lab():
    lab = open(os.path.join(SOURCE, "config", "default", "lab.yaml")).read()
    lab = re.sub(r"\nprotocol:.*$", "\nprotocol:\n  - {station: storage, action: pick}\n"
                 "  - {station: plate_sealer, action: place}\n", lab, flags=re.S)
    # A quicker base than the MiR's (400 mm/s, 8 s docks): the wires and the recoveries are
    # what these cases test, and every second of travel is a second of wall time.
    lab = lab.replace("  speed_mm_s: 400\n", "  speed_mm_s: 1600\n").replace("  dock_time_s: 8\n", "  dock_time_s: 3\n")
    path = os.path.join(WORK, "short_lab.yaml")
    open(path, "w").write(lab)
    return path


class Hil:
    def __init__(self, lab, faults=None, config=None, extra=()):
        self.robot = os.path.join(WORK, "robot.yaml")
        if os.path.exists(self.robot):
            os.remove(self.robot)
        args = [PLATEHAND, "hil", "--lab", lab, "--write-robot", self.robot, "--json", "--seed", "1"] + list(extra)
        if config:
            path = os.path.join(WORK, "hil_config.yaml")
            open(path, "w").write(config)
            args += ["--config", path]
        if faults:
            path = os.path.join(WORK, "faults.yaml")
            open(path, "w").write(faults)
            args += ["--faults", path]
        self.err = open(os.path.join(WORK, "hil.stderr"), "w")
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=self.err, text=True)
        STARTED.append(self.proc)
        end = time.time() + 30
        while not os.path.exists(self.robot):
            if self.proc.poll() is not None:
                fail("platehand hil exited with %s:\n%s" % (self.proc.returncode, open(self.err.name).read()))
            if time.time() > end:
                fail("platehand hil wrote no robot.yaml within 30 s")
            time.sleep(0.05)

    def stop(self):
        self.proc.send_signal(signal.SIGINT)
        out, _ = self.proc.communicate(timeout=30)
        try:
            return self.proc.returncode, json.loads(out)
        except ValueError:
            fail("platehand hil's report is not JSON:\n" + out + open(self.err.name).read())


def run_controller(robot, lab, watch=None, extra=()):
    """platehand run against the HIL world; `watch(line, proc)` sees each progress line."""
    args = [PLATEHAND, "run", "--config", robot, "--lab", lab, "--json", "--trace", os.path.join(WORK, "trace.txt")] + list(extra)
    err_path = os.path.join(WORK, "run.stderr")
    with open(err_path, "w") as err:
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        STARTED.append(proc)
        lines = []
        for line in proc.stderr:
            err.write(line)
            lines.append(line)
            if watch:
                watch(line, proc)
        out = proc.stdout.read()
        proc.wait(timeout=60)
    try:
        report = json.loads(out)
    except ValueError:
        fail("platehand run printed no JSON (exit %s):\n%s%s" % (proc.returncode, out, "".join(lines[-30:])))
    return proc.returncode, report, "".join(lines)


def placement_score(hil_report):
    p = hil_report["placements"]
    if len(p) != 1 or p[0]["instrument"] != "plate_sealer":
        fail("the referee saw %s, not one placement at plate_sealer" % p)
    return p[0]["score"]


def summary(run_report, hil_report):
    loop = run_report["loop"]
    d = run_report.get("drivers", {})
    print("controller loop: missed %s of %s cycles; EGM R1 received %s lost %s; referee: %s; faults fired: %s" % (
        loop.get("missed_cycles"), loop.get("cycles"), d.get("r1", {}).get("received"), d.get("r1", {}).get("lost"),
        [(p["instrument"], p["score"], round(p["dx_mm"], 2), round(p["dy_mm"], 2)) for p in hil_report["placements"]],
        hil_report["faults_fired"]))
    w = hil_report["world_loop"]
    print("longest gap between cycles: controller %s ms, hil world %.1f ms (world missed %s of %s)" % (
        loop.get("longest_gap_ms"), w["longest_gap_us"] / 1e3, w["missed_cycles"], w["cycles"]))
    rt = hil_report["devices"]["r1"]["round_trip_us"]
    print("EGM round trip R1 (hil side): p50 %.0f p99 %.0f max %.0f us" % (rt["p50"], rt["p99"], rt["max"]))
    cam = d.get("camera", {})
    print("camera: %s frames, capture time %s, %s without a stamp, last transfer %.1f ms" % (
        cam.get("frames_received"), cam.get("capture_time"), cam.get("frames_without_stamp"),
        cam.get("last_transfer_ms", 0.0)))


def run_case(faults, config=None):
    """platehand run against a fresh platehand hil on the short lab; both reports."""
    lab = short_lab()
    hil = Hil(lab, faults, config)
    code, report, err = run_controller(hil.robot, lab)
    hil_code, hil_report = hil.stop()
    summary(report, hil_report)
    return code, report, err, hil_code, hil_report


def expect_completed(faults=None, config=None):
    code, report, err, hil_code, hil_report = run_case(faults, config)
    if code != 0 or report.get("completed") != 1:
        fail("the run did not complete (exit %s):\n%s" % (code, err[-3000:]))
    cam = report.get("drivers", {}).get("camera", {})
    if cam.get("capture_time") != "embedded" or cam.get("frames_without_stamp") != 0:
        fail("the frames did not all carry their capture time: %s" % cam)
    if placement_score(hil_report) < 1.0 or hil_code != 0:
        fail("the referee scored %s (hil exit %s)" % (hil_report["placements"], hil_code))
    # The world's truth is not the lab file: each instrument stands off it by the default
    # map error (3 mm, 1 deg), and the controller found them all the same.
    errors = hil_report.get("truth_error", {})
    off = max((abs(e["dx_mm"]) + abs(e["dy_mm"]) for e in errors.values()), default=0.0)
    if len(errors) < 2 or off < 0.5:
        fail("platehand hil ran with its lab file as the truth: %s" % errors)
    for arm in ("r1", "r2"):
        if hil_report["devices"][arm].get("socket_errors") != 0:
            fail("the hil side's EGM %s hit socket errors: %s" % (arm, hil_report["devices"][arm]))
    return report, hil_report, err


def expect_safe_stop(faults, cause_words, plate_at="R2"):
    code, report, err, _, hil_report = run_case(faults)
    if code != 1 or report.get("completed") != 0:
        fail("expected a failed run (exit 1), got exit %s:\n%s" % (code, err[-3000:]))
    failure = report["runs"][0].get("failure", "")
    for w in cause_words:
        if w not in failure:
            fail("the failure does not name '%s': %s" % (w, failure))
    if hil_report["plate_location"] != plate_at:
        fail("after the safe stop the plate is at '%s', not %s" % (hil_report["plate_location"], plate_at))
    print("safe stop: " + failure)
    return report, hil_report


if CASE == "e2e":
    # R2's gripper here is the CAN one (CiA 402 on the RFT's bus), so both CAN devices share
    # one bus; the study's RG2 over Modbus is R2's in every other case.
    report, hil_report, _ = expect_completed(config="sim: {hil: {r2_gripper: canopen_402}}\n")
    g = hil_report["devices"]["r2_gripper"]
    if g.get("wire") != "canopen_402" or g.get("rpdos", 0) == 0 or g.get("heartbeats_sent", 0) == 0:
        fail("R2's CAN gripper was not driven over the bus: %s" % g)
    print("R2's CiA 402 drive: %s" % g)
    print("R2's canopen_402 driver: %s" % report["drivers"].get("r2_gripper"))
elif CASE == "recover":
    # Each fault is triggered by a step the hil side sees, so that it lands in the motion it
    # is meant to hit: the storage's touches (30 s from about 4 s after the dock), R2's
    # approach to the storage's plate (after PrepareForOutput R1, still by the storage, parks
    # first: 2.9 s; R2's approach then takes about 4 s), and the sealer's first
    # marker view (R1 reaches it about 3.5 s after the dock, and a view takes 1 s when no frame comes).
    report, hil_report, err = expect_completed(
        "faults:\n"
        "  - {on: plate_storage.docked, after_s: 12, can_bus_off: {ms: 300}}\n"
        "  - {on: plate_storage.prepare_for_output, after_s: 4.5, egm_drop: {arm: r2, ms: 150}}\n"
        "  - {on: plate_sealer.docked, after_s: 1, camera_freeze: {ms: 5500}}\n"
        "  - {on: plate_storage.labware_removed, instrument_moved: {instrument: plate_sealer, dx_mm: 3, dy_mm: -2, dyaw_deg: 0.5}}\n")
    if len(hil_report["faults_fired"]) != 4:
        fail("not every fault fired: %s" % hil_report["faults_fired"])
    trace = open(os.path.join(WORK, "trace.txt")).read().splitlines()
    print("recoveries in the trace: %s" % [l for l in trace if "again" in l or "not found" in l or "search" in l])
    # Each fault's own recovery, not only the run's end.
    if not any("touch" in l and "trying it again" in l for l in trace):
        fail("the bus-off did not make a touch be done again")
    if not any("R2 move ended stale_stream, trying it again" in l for l in trace):
        fail("R2's EGM drop did not make its move be done again")
    cam = report["drivers"]["camera"]
    if cam.get("capture_timeouts", 0) == 0 or not any("not found" in l for l in trace) \
            or not any("marker search view" in l for l in trace):
        fail("the camera freeze did not end in a marker search (capture timeouts %s)" % cam.get("capture_timeouts"))
elif CASE == "mir_abort":
    expect_safe_stop("faults:\n  - {on: plate_storage.labware_removed, mir_abort: {}}\n", ["abort"])
elif CASE == "ft_stop":
    # Mid-touch at the storage (touches 9-36 s): no plate in R2 yet, it stays in storage.
    expect_safe_stop("faults:\n  - {at_s: 20, ft_stop: {ms: 0}}\n", ["stale"], plate_at="plate_storage[0]")  # still in its slot: never presented
elif CASE == "gripper":
    expect_safe_stop("faults:\n  - {on: plate_sealer.prepare_for_input, gripper_timeout: {arm: r2, ms: 60000}}\n",
                     # R2 watches its gripper every cycle while it carries the plate: it stops
                     # mid-approach, or the release refuses, naming the gripper's timeout.
                     ["R2", "gripper", "faulted (timeout)"])
elif CASE == "kill":
    lab = short_lab()
    hil = Hil(lab)
    killed = {}

    def watch(line, proc):
        # The first touch, at the storage: R1 probes the faces.
        if not killed and "storage" in line and "Touch" in line:
            time.sleep(0.5)
            hil.proc.kill()
            killed["t"] = time.monotonic()

    code, report, err = run_controller(hil.robot, lab, watch)
    stopped = time.monotonic()
    if not killed:
        fail("the run never reached the sealer's touch step:\n" + err[-3000:])
    failure = report["runs"][0].get("failure", "")
    trace = open(os.path.join(WORK, "trace.txt")).read().splitlines()
    first_stale = next((l for l in trace if "stale_stream" in l), "")
    safe_stop = next((l for l in trace if "SAFE STOP" in l), "")
    print("killed platehand hil mid-touch; the controller exited %s %.2f s later: %s" % (code, stopped - killed["t"], failure))
    print("trace (loop time, s): first '%s'; then '%s'" % (first_stale, safe_stop))
    if code != 1 or not ("stale" in failure or "connection_lost" in failure):
        fail("the controller did not stop naming the lost devices (exit %s): %s" % (code, failure))
    if not safe_stop:
        fail("no safe stop in the trace")
elif CASE == "holding":
    import socket
    import urllib.error
    import urllib.request

    lab = short_lab()
    hil = Hil(lab, "faults:\n  - {on: plate_storage.labware_removed, mir_abort: {}}\n")
    state = os.path.join(WORK, "serve-state")
    if os.path.exists(os.path.join(state, "custody.journal")):
        os.remove(os.path.join(state, "custody.journal"))

    class Serve:
        def __init__(self):
            with socket.socket() as so:
                so.bind(("127.0.0.1", 0))
                self.url = "http://127.0.0.1:%d" % so.getsockname()[1]
            self.log = open(os.path.join(WORK, "serve.log"), "a")
            self.proc = subprocess.Popen([PLATEHAND, "serve", "--config", hil.robot, "--lab", lab, "--listen",
                                          self.url[len("http://"):], "--state-dir", state],
                                         stdout=self.log, stderr=self.log)
            STARTED.append(self.proc)
            end = time.time() + 30
            while True:
                try:
                    self.status()
                    return
                except (urllib.error.URLError, ConnectionError):
                    if self.proc.poll() is not None or time.time() > end:
                        fail("serve did not come up:\n" + open(self.log.name).read()[-3000:])
                    time.sleep(0.1)

        def status(self):
            with urllib.request.urlopen(self.url + "/api/v1/status", timeout=10) as r:
                return json.loads(r.read().decode())

        def post(self, path, body):
            req = urllib.request.Request(self.url + path, data=json.dumps(body).encode(), method="POST")
            req.add_header("Authorization", "Bearer " + open(os.path.join(state, "api-token")).read().strip())
            try:
                with urllib.request.urlopen(req, timeout=30) as r:
                    return r.status, json.loads(r.read().decode())
            except urllib.error.HTTPError as e:
                return e.code, json.loads(e.read().decode())

        def stop(self):
            self.proc.send_signal(signal.SIGTERM)
            if self.proc.wait(60) != 0:
                fail("serve exited %s:\n%s" % (self.proc.returncode, open(self.log.name).read()[-3000:]))

    def expect_adopted(svc, when):
        c = svc.status()["custody"]
        if c["plate_at"] != "R2" or c["gripper_mismatch"] is not None:
            fail("%s: the service did not adopt R2 holding the plate: %s" % (when, c))

    svc = Serve()
    code, job = svc.post("/api/v1/jobs", {"protocol": [{"station": "storage", "action": "pick"},
                                                       {"station": "plate_sealer", "action": "place"}]})
    if code != 202:
        fail("submit: %s %s" % (code, job))
    end = time.time() + 240
    while True:
        with urllib.request.urlopen(svc.url + "/api/v1/jobs/" + job["id"], timeout=10) as r:
            j = json.loads(r.read().decode())
        if j["state"] not in ("queued", "running"):
            break
        if time.time() > end:
            fail("the job did not end: %s" % j)
        time.sleep(0.2)
    if j["state"] != "failed" or "abort" not in json.dumps(j).lower():
        fail("the MiR abort did not stop the job: %s" % j)
    expect_adopted(svc, "after the stopped job")
    svc.stop()
    svc = Serve()  # a restart: a new session from the journal
    expect_adopted(svc, "after the restart")
    svc.proc.send_signal(signal.SIGHUP)  # a reload: another new session
    time.sleep(3)
    expect_adopted(svc, "after the reload")
    code, ack = svc.post("/api/v1/reset", {})
    if code != 202:
        fail("reset: %s %s" % (code, ack))
    time.sleep(3)
    expect_adopted(svc, "after the reset")
    # A job that would pick with the plate in R2 is refused by custody; nothing moved.
    code, refused = svc.post("/api/v1/jobs", {"protocol": [{"station": "storage", "action": "pick"}]})
    if code != 409:
        fail("a pick with R2 holding the plate must be refused: %s %s" % (code, refused))
    svc.stop()
    # A new platehand run: its custody is the lab file's start (storage), its gripper says gripped.
    code, report, err = run_controller(hil.robot, lab)
    failure = report["runs"][0].get("failure", "")
    if code != 1 or "R2's gripper reports a plate gripped" not in failure or "custody says R2 holds none" not in failure:
        fail("the new run did not refuse naming both facts (exit %s): %s" % (code, failure))
    steps = report["runs"][0]["steps"]
    if len(steps) != 1 or steps[0]["outcome"] != "refused":
        fail("the new run moved: %s" % steps)
    hil_code, hil_report = hil.stop()
    if hil_report["placements"] or hil_report["plate_location"] != "R2":
        fail("the plate was released: placements %s, plate at %s" % (hil_report["placements"], hil_report["plate_location"]))
    print("holding: the plate stayed in R2 through serve's restart, reload and reset and a new run; the run "
          "refused: " + failure)
elif CASE == "batch":
    # A batch of two plates across processes: platehand hil starts them in the slots the
    # batch file says, the controller checks each store's report of its slots against
    # custody, and the referee judges every placement per plate. Both go from storage to
    # discard (slots at each end; the second transfer reuses both touch poses): every second
    # here is wall time.
    lab = short_lab()
    batch = os.path.join(WORK, "batch.yaml")
    open(batch, "w").write("plates:\n"
                           "  - {id: BC01, workflow: [storage, discard]}\n"
                           "  - {id: BC02, slot: 3, workflow: [storage, discard]}\n")
    hil = Hil(lab, extra=["--batch", batch])
    code, report, err = run_controller(hil.robot, lab, extra=["--batch", batch])
    hil_code, hil_report = hil.stop()
    if code != 0 or not report.get("completed"):
        fail("the batch did not complete (exit %s):\n%s" % (code, err[-3000:]))
    placed = sorted((p["plate"], p["instrument"], p["score"]) for p in hil_report["placements"])
    if placed != [("BC01", "discard", 1.0), ("BC02", "discard", 1.0)] or hil_code != 0:
        fail("the referee saw %s (hil exit %s)" % (hil_report["placements"], hil_code))
    at = {p["id"]: p["at"] for p in hil_report["plates"]}
    if sorted(at.values()) != ["discard[0]", "discard[1]"]:
        fail("the plates did not end in discard's slots: %s" % at)
    positions = [(s.get("plate"), s["station"], s["action"], s.get("position")) for s in report["steps"]]
    print("batch across processes: makespan %.1f min; steps %s; plates at %s" % (
        report.get("makespan_s", 0) / 60, positions, at))
    # A world whose storage holds one plate (P001 in slot 0) and that batch of two: refused
    # before anything moves, naming the slot the store reports empty.
    hil = Hil(lab)
    code, report, err = run_controller(hil.robot, lab, extra=["--batch", batch])
    hil_code, hil_report = hil.stop()
    failure = report.get("failure", "")
    if code != 1 or "plate_storage" not in failure or "BC02" not in failure:
        fail("a batch the store's report disagrees with was not refused naming it (exit %s): %s" % (code, failure))
    if hil_report["placements"] or hil_report["plate_location"] != "plate_storage[0]":
        fail("the refused batch moved a plate: %s, %s" % (hil_report["placements"], hil_report["plate_location"]))
    print("refused: " + failure)
else:
    fail("unknown case " + CASE)
print("ok: " + CASE)
