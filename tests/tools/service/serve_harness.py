"""The harness of serve_test.py: its arguments, the job lists, the service under test
(`Service`), the notify socket and the helpers every case uses."""
import atexit
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

PLATEHAND, WORK, CASE = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(WORK, exist_ok=True)
SHORT = [{"station": "storage", "action": "pick"}, {"station": "plate_sealer", "action": "place"}]
ROUND_TRIP = [{"station": "plate_sealer", "action": "pick"}, {"station": "plate_sealer", "action": "place"}]


STARTED = []  # every serve this case started: a failing case leaves none behind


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


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Service:
    def __init__(self, state_dir, extra=(), env=None, config=None):
        self.state_dir = state_dir
        self.extra = list(extra)
        self.env = env or os.environ.copy()
        self.config = config
        self.spawn()

    def spawn(self):
        # free_port() frees the port it found: another test running beside this one can
        # take it before serve binds. wait_up() then starts again on a fresh port.
        self.port = free_port()
        self.url = "http://127.0.0.1:%d" % self.port
        args = [PLATEHAND, "serve", "--listen", "127.0.0.1:%d" % self.port, "--state-dir", self.state_dir]
        if self.config:
            args += ["--config", self.config]
        self.log = open(os.path.join(WORK, "serve-%d.log" % self.port), "w")
        self.proc = subprocess.Popen(args + self.extra, env=self.env, stdout=self.log, stderr=self.log)
        STARTED.append(self.proc)

    def wait_up(self, timeout=30):
        end = time.time() + timeout
        respawns = 0
        while time.time() < end:
            if self.proc.poll() is not None:
                text = open(self.log.name).read()
                if "cannot bind" in text and respawns < 3:
                    respawns += 1
                    self.spawn()
                    continue
                fail("serve exited with %s:\n%s" % (self.proc.returncode, text))
            try:
                self.get("/api/v1/status")
                return
            except (urllib.error.URLError, ConnectionError):
                time.sleep(0.05)
        fail("serve did not answer within %d s" % timeout)

    def token(self):
        with open(os.path.join(self.state_dir, "api-token")) as f:
            return f.read().strip()

    def request(self, method, path, body=None, token=True):
        data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
        req = urllib.request.Request(self.url + path, data=data, method=method)
        if token:
            req.add_header("Authorization", "Bearer " + (token if isinstance(token, str) else self.token()))
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                return r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            return e.code, e.read().decode()

    def get(self, path):
        code, text = self.request("GET", path, token=False)
        return json.loads(text) if path.startswith("/api") else text

    def stop(self, sig=signal.SIGTERM, timeout=30):
        self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            fail("serve did not stop within %d s of signal %d" % (timeout, sig))


def wait_job(svc, job_id, timeout=120):
    end = time.time() + timeout
    while time.time() < end:
        job = svc.get("/api/v1/jobs/" + job_id)
        if job["state"] not in ("queued", "running"):
            return job
        time.sleep(0.1)
    fail("job %s did not end in %d s" % (job_id, timeout))


def notify_socket():
    path = os.path.join(tempfile.mkdtemp(dir=WORK), "notify")
    s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    s.bind(path)
    s.settimeout(0.1)
    return s, path


def messages(sock, seconds):
    out = []
    end = time.time() + seconds
    while time.time() < end:
        try:
            out.append(sock.recv(4096).decode())
        except socket.timeout:
            pass
    return out


def fresh(name):
    """A state folder of this case's own, empty (no journal left from an earlier run)."""
    import shutil
    path = os.path.join(WORK, name)
    shutil.rmtree(path, ignore_errors=True)
    return path
