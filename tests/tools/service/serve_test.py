#!/usr/bin/python3
"""End-to-end tests of `platehand serve`, run by CTest: the systemd notify protocol and the
watchdog (a NOTIFY_SOCKET of our own), the HTTP API with SSE and /metrics (parsed with
Debian's python3-prometheus-client), plate custody across kill -9 and a torn journal, and
the status page in headless Chromium.

usage: serve_test.py PLATEHAND WORKDIR notify|stall|health|api|custody|torn|page|fault
"""
import json
import os
import re
import signal
import socket
import subprocess
import time
import urllib.error
import urllib.request

from prometheus_client.parser import text_string_to_metric_families

from serve_harness import *  # noqa: F401,F403 (arguments, Service, helpers)
from serve_page_case import case_page


def case_notify():
    sock, path = notify_socket()
    env = os.environ.copy()
    env.update(NOTIFY_SOCKET=path, WATCHDOG_USEC="2000000")
    svc = Service(fresh("notify-state"), env=env)
    got = []
    end = time.time() + 30
    while not any("READY=1" in m for m in got) and time.time() < end:
        got += messages(sock, 0.2)
    if not any("READY=1" in m for m in got):
        fail("no READY=1 within 30 s: %s" % got)
    if not any("STATUS=" in m for m in got):
        fail("no STATUS= before READY: %s" % got)
    window = messages(sock, 3.0)
    pings = sum(m.count("WATCHDOG=1") for m in window)
    # WatchdogSec 2 s: pinged every 0.5 s, so about 6 in 3 s; at least one per half interval.
    if pings < 4:
        fail("only %d WATCHDOG=1 in 3 s with WATCHDOG_USEC=2000000: %s" % (pings, window))
    t0 = time.time()
    svc.proc.send_signal(signal.SIGTERM)
    rest = messages(sock, 1.0)
    code = svc.proc.wait(30)
    took = time.time() - t0
    if not any("STOPPING=1" in m for m in rest):
        fail("no STOPPING=1 after SIGTERM: %s" % rest)
    if code != 0:
        fail("exit %d after SIGTERM, expected 0" % code)
    if took > 30:
        fail("stopping took %.1f s, over TimeoutStopSec=30" % took)
    print("notify: READY, %d pings in 3 s, STOPPING=1, exit 0 in %.2f s" % (pings, took))


def watched_service(name, robot_yaml, extra):
    """A service under a 1 s systemd watchdog, its notify socket ours, with robot.yaml given."""
    sock, path = notify_socket()
    env = os.environ.copy()
    env.update(NOTIFY_SOCKET=path, WATCHDOG_USEC="1000000")
    cfg = os.path.join(WORK, name + "-robot.yaml")
    with open(cfg, "w") as f:
        f.write(robot_yaml)
    return Service(fresh(name + "-state"), extra=extra, env=env, config=cfg), sock


def pings_after_draining(sock, seconds):
    """WATCHDOG=1 pings in the next `seconds`, after dropping what queued up before."""
    while messages(sock, 0.05):
        pass
    return sum(m.count("WATCHDOG=1") for m in messages(sock, seconds))


def case_stall():
    svc, sock = watched_service("stall", "loop: {progress_timeout_s: 2}\n", ["--test-stall-rt-after", "2"])
    got = []
    end = time.time() + 30
    while not any("READY=1" in m for m in got) and time.time() < end:
        got += messages(sock, 0.2)
    before = sum(m.count("WATCHDOG=1") for m in messages(sock, 1.0))
    if before < 2:
        fail("the watchdog was not pinged before the stall (%d pings)" % before)
    time.sleep(2.5)  # the stall starts 2 s after start
    after = pings_after_draining(sock, 2.5)
    if after != 0:
        fail("a stalled RT loop must stop the pings; got %d in 2.5 s" % after)
    status = svc.get("/api/v1/status")
    svc.stop(timeout=30)
    print("stall: %d pings before, 0 after the RT loop stalled; status %s, loop.stalled %s" %
          (before, status["state"], status["loop"]["stalled"]))


def case_health():
    """A device that dies while the service is idle: its health comes from its driver's
    stream (R1's EGM, on the real clock, answered by its simulated peer in-process), so the
    status and /metrics show it faulted naming the stale stream, the service faults, and
    the watchdog stops."""
    svc, sock = watched_service("health", "loop: {clock: real}\ndrivers: {r1: {type: abb_egm, peer: sim}}\n",
                                ["--test-drop-r1-egm-after", "4"])
    svc.wait_up()
    st = svc.get("/api/v1/status")
    sick = {d: v["health"] for d, v in st["drivers"].items() if v["health"] is not None and not v["health"]["ok"]}
    if sick or st["state"] != "idle":
        fail("before the drop every device must be healthy and the service idle: %s %s" % (st["state"], sick))
    before = sum(m.count("WATCHDOG=1") for m in messages(sock, 1.0))
    if before < 2:
        fail("the watchdog was not pinged while healthy (%d pings)" % before)
    # A dead stream stays faulted: three reads in a row. (On a loaded machine a live stream
    # with a 12 ms bound can be late for one read, and the service rightly says so.)
    end = time.time() + 15
    streak, r1 = 0, None
    while time.time() < end and streak < 3:
        r1 = svc.get("/api/v1/status")["drivers"]["r1"]["health"]
        streak = streak + 1 if not r1["ok"] and "stale stream" in r1["cause"] else 0
        time.sleep(0.05)
    if streak < 3:
        fail("R1's dead EGM stream was not faulted: %s" % r1)
    r2 = [svc.get("/api/v1/status")["drivers"]["r2"]["health"] for _ in range(10)]
    if not any(h["ok"] for h in r2):
        fail("R2 is alive and must stay healthy: %s" % r2[-1])
    end = time.time() + 5
    while time.time() < end and svc.get("/api/v1/status")["state"] != "faulted":
        time.sleep(0.05)
    st = svc.get("/api/v1/status")
    if st["state"] != "faulted" or "r1" not in (st["fault"] or {}).get("cause", ""):
        fail("an idle device fault must fault the service naming it: %s %s" % (st["state"], st["fault"]))
    metrics = {(m.name, tuple(sorted(smp.labels.items()))): smp.value
               for m in text_string_to_metric_families(svc.get("/metrics")) for smp in m.samples}
    if metrics.get(("platehand_device_healthy", (("device", "r1"),))) != 0 or \
            metrics.get(("platehand_device_healthy", (("device", "r2"),))) != 1:
        fail("/metrics platehand_device_healthy does not say r1 0, r2 1")
    after = pings_after_draining(sock, 2.0)
    if after != 0:
        fail("a faulted device must stop the watchdog pings; got %d in 2 s" % after)
    svc.stop()
    print("health: r1 faulted (%s, bound %s ms), service faulted (%s), watchdog stopped (%d pings before, 0 after)" %
          (r1["cause"], r1.get("stale_after_ms"), st["fault"]["cause"], before))


def case_api():
    cfg = os.path.join(WORK, "api-robot.yaml")
    with open(cfg, "w") as f:
        f.write("rt: {priority: 80}\n")
    svc = Service(fresh("api-state"), extra=["--queue", "1"], config=cfg)
    svc.wait_up()
    code, _ = svc.request("POST", "/api/v1/jobs", {"protocol": "cmc"}, token=False)
    if code != 401:
        fail("no token: %d, expected 401" % code)
    code, _ = svc.request("POST", "/api/v1/jobs", {"protocol": "cmc"}, token="wrong-token-0123456789")
    if code != 401:
        fail("wrong token: %d, expected 401" % code)
    code, text = svc.request("POST", "/api/v1/jobs", b"{not json")
    if code != 400:
        fail("bad JSON: %d, expected 400" % code)
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": [{"station": "nowhere", "action": "pick"}]})
    if code != 400 or json.loads(text)["error"]["field"] != "protocol[0].station":
        fail("unknown station: %d %s" % (code, text))
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": "cmc", "runs": 0})
    if code != 400 or json.loads(text)["error"]["field"] != "runs":
        fail("runs 0: %d %s" % (code, text))
    # Every answer at once, with a JSON body: a POST without a length, a path under the
    # wrong method, a path that is not there.
    def raw(method, path, head):
        with socket.create_connection(("127.0.0.1", svc.port), timeout=10) as c:
            t0 = time.time()
            c.sendall(("%s %s HTTP/1.1\r\nHost: x\r\n%s\r\n" % (method, path, head)).encode())
            data = b""
            while b"\r\n\r\n" not in data or len(data.split(b"\r\n\r\n", 1)[1]) < 2:
                chunk = c.recv(65536)
                if not chunk:
                    break
                data += chunk
            head_text, _, body = data.partition(b"\r\n\r\n")
            return int(head_text.split()[1]), head_text.decode(), body.decode(), time.time() - t0
    token_text = open(os.path.join(svc.state_dir, "api-token")).read().strip()
    code, head, body, took = raw("POST", "/api/v1/jobs", "Authorization: Bearer %s\r\n" % token_text)
    if code != 411 or took > 2.0 or json.loads(body)["error"]["code"] != "length_required":
        fail("a POST without a body: %d after %.1f s, %r" % (code, took, body))
    code, head, body, took = raw("GET", "/api/v1/fault/ack", "")
    if code != 405 or "Allow: POST" not in head or "takes POST" not in json.loads(body)["error"]["message"]:
        fail("GET on a POST path: %d %r %r" % (code, head, body))
    code, head, body, took = raw("GET", "/api/v1/nothing", "")
    if code != 404 or json.loads(body)["error"]["code"] != "not_found":
        fail("an unknown path: %d %r" % (code, body))
    # ctl as its help says: global options before the command, and the server's field kept.
    token = os.path.join(svc.state_dir, "api-token")
    ctl = lambda *a: subprocess.run([PLATEHAND, "ctl", "--url", svc.url, "--token-file", token] + list(a),
                                    capture_output=True, text=True, timeout=120)
    r = ctl("job", "job-nonexistent")
    if r.returncode != 1 or "unknown argument" in r.stderr or "404" not in r.stderr:
        fail("ctl [options] job ID: %d %s" % (r.returncode, r.stderr))
    r = ctl("abort", "job-nonexistent")
    if r.returncode != 1 or "unknown argument" in r.stderr:
        fail("ctl [options] abort ID: %d %s" % (r.returncode, r.stderr))
    r = ctl("submit", "--protocol", "storage:pick,nowhere:place")
    if r.returncode != 1 or "unknown station 'nowhere'" not in r.stderr or "(protocol[1].station)" not in r.stderr:
        fail("ctl submit with a bad station keeps the field: %d %s" % (r.returncode, r.stderr))
    r = ctl("submit", "--plates", "2", "--schedule", "fastest")
    if r.returncode != 1 or "(schedule)" not in r.stderr:
        fail("ctl submit --plates with a bad --schedule keeps the field: %d %s" % (r.returncode, r.stderr))
    r = ctl("submit", "--plates", "2", "--runs", "2")
    if r.returncode != 2 or "--plates" not in r.stderr:
        fail("ctl submit --plates --runs: %d %s" % (r.returncode, r.stderr))
    # A short job, followed with SSE to done.
    events = urllib.request.urlopen(svc.url + "/api/v1/events", timeout=60)
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": SHORT, "strategy": "CV+TF"})
    if code != 202:
        fail("submit: %d %s" % (code, text))
    job_id = json.loads(text)["id"]
    seen, etype, done = set(), None, None
    end = time.time() + 120
    while time.time() < end and done is None:
        line = events.readline().decode()
        if line.startswith("event: "):
            etype = line[7:].strip()
            seen.add(etype)
        elif line.startswith("data: ") and etype == "job":
            d = json.loads(line[6:])
            if d.get("id") == job_id and d.get("state") not in ("queued", "running"):
                done = d["state"]
    events.close()
    if done != "done":
        fail("SSE: job %s ended %s (events seen: %s)" % (job_id, done, sorted(seen)))
    for t in ("status", "state", "progress", "step", "custody", "job"):
        if t not in seen:
            fail("SSE: no '%s' event (seen %s)" % (t, sorted(seen)))
    job = svc.get("/api/v1/jobs/" + job_id)
    steps = job["runs"][0]["steps"]
    if [s["outcome"] for s in steps] != ["picked", "success"] or steps[1]["score"] != 1.0:
        fail("job steps: %s" % steps)
    # /metrics, parsed as Prometheus text.
    families = {f.name: f for f in text_string_to_metric_families(svc.get("/metrics"))}
    for name in ("platehand_loop_wakeup_latency_seconds", "platehand_loop_execution_seconds", "platehand_loop_overruns",
                 "platehand_loop_missed_cycles", "platehand_stale_stream_cycles", "platehand_contacts_detected",
                 "platehand_placements", "platehand_recoveries", "platehand_driver_errors", "platehand_job_duration_seconds"):
        if name not in families:
            fail("metrics: no family %s (have %s)" % (name, sorted(families)))
    # Counters and histogram counts are integers as written (a double at 6 significant
    # digits loses a count's low digits past 10^6), and two scrapes' deltas match the loop's own.
    def scrape():
        text = svc.get("/metrics")
        fams = {f.name: f for f in text_string_to_metric_families(text)}
        counted = {ln.split()[2]: ln.split()[3] for ln in text.splitlines() if ln.startswith("# TYPE ")}
        for ln in text.splitlines():
            if not ln or ln.startswith("#"):
                continue
            name = ln.split("{")[0].split(" ")[0]
            family = next((f for f, t in counted.items() if t in ("counter", "histogram") and
                           name in (f, f + "_total", f + "_bucket", f + "_count")), None)
            if family and not ln.rsplit(" ", 1)[1].isdigit():
                fail("metrics: %r is not written as an integer" % ln)
        cycles = [x.value for x in fams["platehand_loop_cycles"].samples][0]
        return cycles, svc.get("/api/v1/status")["loop"]["cycles"]
    m1, s1 = scrape()
    time.sleep(1.0)
    m2, s2 = scrape()
    if m2 - m1 <= 0 or abs((m2 - m1) - (s2 - s1)) > 0.05 * (s2 - s1) + 50:
        fail("metrics: loop cycles moved %d between scrapes, the status's %d" % (m2 - m1, s2 - s1))
    success = [s.value for s in families["platehand_placements"].samples if s.labels.get("outcome") == "success"]
    contacts = [s.value for s in families["platehand_contacts_detected"].samples][0]
    if success != [1.0] or contacts < 12:
        fail("metrics: placements success %s, contacts %s" % (success, contacts))
    # The queue holds one job: a third submission while one runs and one waits is refused.
    codes = [svc.request("POST", "/api/v1/jobs", {"protocol": ROUND_TRIP, "runs": 3})[0] for _ in range(3)]
    if 429 not in codes:
        fail("a full queue was not refused: %s" % codes)
    # SIGHUP: an invalid file is rejected and the old configuration kept.
    time.sleep(0.2)
    for jid in [j["id"] for j in svc.get("/api/v1/status")["recent_jobs"]]:
        wait_job(svc, jid)
    with open(cfg, "w") as f:
        f.write("loop: {period_ms: 1e9}\n")
    svc.proc.send_signal(signal.SIGHUP)
    end = time.time() + 10
    while time.time() < end and not svc.get("/api/v1/status")["reload_error"]:
        time.sleep(0.1)
    st = svc.get("/api/v1/status")
    if not st["reload_error"] or "loop.period_ms" not in st["reload_error"]:
        fail("SIGHUP with a bad file: reload_error %s" % st["reload_error"])
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": ROUND_TRIP})
    if code != 202 or wait_job(svc, json.loads(text)["id"])["state"] != "done":
        fail("after a rejected reload the old configuration must still run jobs: %d %s" % (code, text))
    with open(cfg, "w") as f:
        f.write("rt: {priority: 70}\n")
    svc.proc.send_signal(signal.SIGHUP)
    end = time.time() + 10
    while time.time() < end and svc.get("/api/v1/status")["reload_error"]:
        time.sleep(0.1)
    if svc.get("/api/v1/status")["reload_error"]:
        fail("a good file after SIGHUP did not clear reload_error")
    code, text = svc.request("POST", "/api/v1/fault/ack", {})
    if code != 200:
        fail("ack without a fault: %d %s" % (code, text))
    if svc.stop() != 0:
        fail("SIGTERM: non-zero exit")
    print("api: 401/400/429 refused, job %s done over SSE, %d metric families parsed, SIGHUP reload checked" %
          (job_id, len(families)))


def case_fault():
    svc = Service(fresh("fault-state"), extra=["--test-marker-never-visible"])
    svc.wait_up()
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": SHORT})
    job = wait_job(svc, json.loads(text)["id"])
    st = svc.get("/api/v1/status")
    if job["state"] != "failed" or st["state"] != "faulted" or not st["fault"]:
        fail("a SafeStop must fault the service: job %s, status %s %s" % (job["state"], st["state"], st["fault"]))
    if job["runs"][0]["steps"][-1]["outcome"] != "safe_stop":
        fail("the step did not end in SafeStop: %s" % job["runs"][0]["steps"][-1])
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": SHORT})
    if code != 409 or json.loads(text)["error"]["code"] != "faulted":
        fail("a faulted service must refuse jobs until the fault is acknowledged: %d %s" % (code, text))
    failed_id = job["id"]
    code, text = svc.request("POST", "/api/v1/jobs/%s/resume" % failed_id, {})
    if code != 409 or json.loads(text)["error"]["code"] != "faulted":
        fail("resume before the ack must be refused: %d %s" % (code, text))
    code, text = svc.request("POST", "/api/v1/reset", {})
    if code != 409:
        fail("reset before the ack must be refused: %d %s" % (code, text))
    # The client: ack, then a job followed to its end.
    token = os.path.join(svc.state_dir, "api-token")
    ack = subprocess.run([PLATEHAND, "ctl", "--url", svc.url, "--token-file", token, "ack", "--json"],
                         capture_output=True, text=True, timeout=30)
    if ack.returncode != 0 or svc.get("/api/v1/status")["state"] != "idle":
        fail("ctl ack: %d %s %s" % (ack.returncode, ack.stdout, ack.stderr))
    reset = subprocess.run([PLATEHAND, "ctl", "--url", svc.url, "--token-file", token, "reset"], capture_output=True,
                           text=True, timeout=30)
    if reset.returncode != 0:
        fail("ctl reset after the ack: %s %s" % (reset.stdout, reset.stderr))
    # Resume: the failed pick and the place after it, now that the camera sees again.
    code, text = svc.request("POST", "/api/v1/jobs/%s/resume" % failed_id, {})
    if code != 202:
        fail("resume after the ack: %d %s" % (code, text))
    resumed = wait_job(svc, json.loads(text)["id"])
    if resumed["state"] != "done" or [s["action"] for s in resumed["runs"][0]["steps"]] != ["pick", "place"]:
        fail("the resumed job: %s" % resumed)
    run = subprocess.run([PLATEHAND, "ctl", "--url", svc.url, "--token-file", token, "submit", "--protocol",
                          "plate_sealer:pick,plate_sealer:place", "--wait"], capture_output=True, text=True, timeout=120)
    if run.returncode != 0 or "done" not in run.stdout:
        fail("ctl submit --wait after the ack: %d %s %s" % (run.returncode, run.stdout, run.stderr))
    # Readable: each step with its outcome, score and time, no raw JSON.
    if not re.search(r"run 1 +plate_sealer +pick +picked .* s", run.stdout) or \
            not re.search(r"run 1 +plate_sealer +place +success +score 1\.0 +[0-9.]+ s", run.stdout) or "{" in run.stdout:
        fail("ctl submit --wait prints readable steps: %s" % run.stdout)
    status = subprocess.run([PLATEHAND, "ctl", "--url", svc.url, "status"], capture_output=True, text=True, timeout=30)
    if status.returncode != 0 or "plate: plate_sealer" not in status.stdout:
        fail("ctl status: %s %s" % (status.stdout, status.stderr))
    svc.stop()
    print("fault: SafeStop faulted the service (%s); jobs, resume and reset refused until ctl ack; then reset, "
          "resume and a new job ran" % st["fault"]["cause"])


def journal_plate(path):
    last = None
    with open(path) as f:
        for line in f:
            if line.endswith("\n"):
                last = json.loads(line[9:])
    return last["plate_at"] if last else None


def wait_picked(svc):
    """The status once run 1's pick is done: custody has the plate in R2 and the job lists
    the step. The service journals the custody record, then records (and persists) the
    step: a status read between the two saw R2 and no step yet (fresh clones, stop 38)."""
    end = time.time() + 60
    st = svc.get("/api/v1/status")
    while time.time() < end and not (st["custody"]["plate_at"] == "R2" and
                                     any(s["action"] == "pick" and s["run"] == 1 for s in st["recent_steps"])):
        time.sleep(0.01)
        st = svc.get("/api/v1/status")
    return st


def case_custody():
    state = fresh("custody-state")
    svc = Service(state)
    svc.wait_up()
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": "cmc"})
    if code != 202:
        fail("submit: %d %s" % (code, text))
    job_id = json.loads(text)["id"]
    st = wait_picked(svc)
    if st["custody"]["interrupted_job"] is not None:
        fail("a job running normally is reported interrupted: %s" % st["custody"])
    svc.proc.kill()  # kill -9, mid-job
    svc.proc.wait()
    believed = journal_plate(os.path.join(state, "custody.journal"))
    svc2 = Service(state)
    svc2.wait_up()
    c = svc2.get("/api/v1/status")["custody"]
    if c["plate_at"] != believed or c["interrupted_job"] != job_id:
        fail("after kill -9: custody %s; the journal's last record says %s, job %s" % (c, believed, job_id))
    # The history survived the restart: the interrupted job is listed with its finished
    # steps, and `ctl resume` goes on from where it stopped, under a new id.
    recent = {j["id"]: j["state"] for j in svc2.get("/api/v1/status")["recent_jobs"]}
    if recent.get(job_id) != "interrupted":
        fail("after the restart the job history lacks %s as interrupted: %s" % (job_id, recent))
    before = svc2.get("/api/v1/jobs/" + job_id)
    if [st["action"] for r in before["runs"] for st in r["steps"]][:1] != ["pick"]:
        fail("the interrupted job's finished steps were not kept: %s" % before)
    code, text = svc2.request("POST", "/api/v1/jobs", {"protocol": "cmc"})
    if code != 409 or json.loads(text)["error"]["code"] != "custody_conflict":
        fail("a protocol that contradicts the custody must be refused: %d %s" % (code, text))
    token = os.path.join(state, "api-token")
    r = subprocess.run([PLATEHAND, "ctl", "--url", svc2.url, "--token-file", token, "resume", job_id],
                       capture_output=True, text=True, timeout=60)
    m = re.match(r"(job-\d+) queued", r.stdout)
    if r.returncode != 0 or not m or m.group(1) in recent:
        fail("ctl resume %s after the restart: %d %r %r (ids before: %s)" % (job_id, r.returncode, r.stdout, r.stderr, sorted(recent)))
    resumed = wait_job(svc2, m.group(1))
    if resumed["state"] != "done" or resumed["runs"][0]["steps"][0]["action"] != "place":
        fail("the resumed job: %s" % resumed)
    # An operator's abort is recorded as one, naming the API call.
    code, text = svc2.request("POST", "/api/v1/jobs", {"protocol": "cmc"})
    aborted_id = json.loads(text)["id"]
    mid = wait_picked(svc2)
    if not any(st["action"] == "pick" and st["run"] == 1 for st in mid["recent_steps"]):
        fail("mid-run, recent_steps does not list the run's finished pick: %s" % mid["recent_steps"])
    r = subprocess.run([PLATEHAND, "ctl", "--url", svc2.url, "--token-file", token, "abort", aborted_id],
                       capture_output=True, text=True, timeout=60)
    ab = wait_job(svc2, aborted_id)
    if ab["state"] != "aborted" or "aborted by the operator through POST /api/v1/jobs/%s/abort" % aborted_id not in ab.get("failure", "") \
            or "signal" in ab.get("failure", ""):
        fail("an operator abort: %s %s" % (ab["state"], ab.get("failure")))
    # The abort stopped the job where it was: the custody names the plate's place (R2, or
    # the instrument it had just been placed in), never nothing.
    if not svc2.get("/api/v1/status")["custody"]["plate_at"]:
        fail("after the abort the custody lost the plate: %s" % svc2.get("/api/v1/status")["custody"])
    svc2.stop()
    print("custody: killed with the plate believed at %s; restart reported it and job %s as interrupted, resumed as %s; "
          "an operator abort recorded as one" % (believed, job_id, m.group(1)))


def case_torn():
    state = fresh("torn-state")
    os.makedirs(state, exist_ok=True)
    import zlib
    lines = []
    for seq, (event, at) in enumerate([("job_started", "plate_storage"), ("picked", "R2")], start=1):
        body = json.dumps({"seq": seq, "event": event, "plate_at": at, "job": "job-7", "time": "2026-12-15T00:00:00Z"},
                          separators=(",", ":"))
        lines.append("%08x %s\n" % (zlib.crc32(body.encode()), body))
    good = "".join(lines)
    with open(os.path.join(state, "custody.journal"), "w") as f:
        f.write(good + '1234abcd {"seq":3,"event":"pla')  # power lost mid-write
    svc = Service(state)
    svc.wait_up()
    c = svc.get("/api/v1/status")["custody"]
    if c["plate_at"] != "R2" or c["interrupted_job"] != "job-7" or "torn" not in (c["journal_warning"] or ""):
        fail("torn journal: %s" % c)
    with open(os.path.join(state, "custody.journal")) as f:
        if f.read() != good:
            fail("the torn tail was not cut off")
    svc.request("POST", "/api/v1/custody/resolve", {"plate_at": "plate_storage"})
    with open(os.path.join(state, "custody.journal")) as f:
        for line in f:
            if "%08x" % zlib.crc32(line[9:-1].encode()) != line[:8]:
                fail("a record appended after the cut is corrupt: %r" % line)
    svc.stop()
    print("torn: reported (%s), cut, and appended after cleanly" % c["journal_warning"])


{"notify": case_notify, "stall": case_stall, "health": case_health, "api": case_api, "custody": case_custody, "torn": case_torn,
 "page": case_page, "fault": case_fault}[CASE]()
