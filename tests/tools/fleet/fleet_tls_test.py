#!/usr/bin/python3
"""The fleet over TLS, end to end: Debian's mosquitto with a TLS listener that asks every
client for a certificate (require_certificate), certificates made here with the openssl
command line, `platehand serve` as the AGV (robot.yaml's fleet: block with its CA, cert
and key) in the built-in simulated lab, and `platehand fleet` as the master control
(--ca-file, --cert-file, --key-file).

- one plate through the lab's protocol: every hop done by the served robot through its
  station executor, each processor's run with it, exit 0, the plate discarded by custody;
- the master with a CA that did not sign the broker's certificate never connects (exit 1,
  no connect), nor does one without a certificate of its own;
- a client speaking plain MQTT to the TLS port gets no session.

usage: fleet_tls_test.py PLATEHAND
"""
import json
import pathlib
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent / "drivers" / "vda5050"))
from mqtt_peer_test import free_port  # noqa: E402

import paho.mqtt.client as mqtt  # noqa: E402


def openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def make_ca(work, name):
    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", f"/CN={name}",
            "-keyout", f"{name}.key", "-out", f"{name}.crt", cwd=work)


def make_cert(work, ca, name, server):
    ext = work / f"{name}.ext"
    ext.write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth\n" if server
                   else "extendedKeyUsage=clientAuth\n")
    openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", f"/CN={name}", "-keyout", f"{name}.key", "-out", f"{name}.csr", cwd=work)
    openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.crt", "-CAkey", f"{ca}.key", "-CAcreateserial", "-days", "2",
            "-extfile", ext.name, "-out", f"{name}.crt", cwd=work)


def main():
    platehand = sys.argv[1]
    work = pathlib.Path(tempfile.mkdtemp(prefix="fleet-tls-"))
    make_ca(work, "ca")
    make_ca(work, "rogue-ca")
    make_cert(work, "ca", "broker", True)
    make_cert(work, "ca", "robot", False)
    make_cert(work, "ca", "master", False)
    # mosquitto started as root drops to its own user, which must read the broker's files
    # (throwaway test keys).
    work.chmod(0o755)
    for f in work.iterdir():
        f.chmod(0o644)
    port, http_port = free_port(), free_port()
    (work / "mosquitto.conf").write_text(
        f"listener {port} 127.0.0.1\ncafile {work}/ca.crt\ncertfile {work}/broker.crt\nkeyfile {work}/broker.key\n"
        "require_certificate true\nallow_anonymous true\npersistence false\nlog_type error\n")
    broker = subprocess.Popen(["mosquitto", "-c", str(work / "mosquitto.conf")])
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            break
        except OSError:
            time.sleep(0.05)
    uri = f"ssl://127.0.0.1:{port}"
    robot_yaml = work / "robot.yaml"
    robot_yaml.write_text(f"fleet: {{broker: '{uri}', serial_number: tls-r1, keepalive_s: 2, ca_file: {work}/ca.crt, "
                          f"cert_file: {work}/robot.crt, key_file: {work}/robot.key}}\n")
    serve = subprocess.Popen([platehand, "serve", "--config", str(robot_yaml), "--listen", f"127.0.0.1:{http_port}",
                              "--state-dir", str(work / "state")], stdout=subprocess.DEVNULL)
    failures, passed = [], []

    def status():
        with urllib.request.urlopen(f"http://127.0.0.1:{http_port}/api/v1/status", timeout=10) as r:
            return json.loads(r.read())

    def master(*extra, plates=1, timeout=300):
        p = subprocess.run([platehand, "fleet", "--broker", uri, "--robots", "tls-r1", "--plates", str(plates), "--json",
                            "--timeout", str(timeout), *extra], capture_output=True, text=True, timeout=timeout + 60)
        return p.returncode, json.loads(p.stdout) if p.stdout.strip().startswith("{") else {"stderr": p.stderr}

    try:
        deadline = time.monotonic() + 60
        st = None
        while time.monotonic() < deadline:
            try:
                st = status()
                if st["fleet"] and st["fleet"]["connected"]:
                    break
            except OSError:
                pass
            time.sleep(0.2)
        if not (st and st["fleet"] and st["fleet"]["connected"]):
            raise RuntimeError(f"serve never connected to the TLS broker: {st and st['fleet']}")
        passed.append("serve connected over TLS with its own certificate")

        code, out = master("--ca-file", f"{work}/ca.crt", "--cert-file", f"{work}/master.crt", "--key-file", f"{work}/master.key")
        s = out.get("summary", {})
        runs = [t for t in out.get("transfers", []) if t["run"] and t["phase"] == "done"]
        if code != 0 or s.get("done") != s.get("transfers") or s.get("transfers") != 4 or len(runs) != 3:
            failures.append(f"one plate over TLS: exit {code}, {s}, {len(runs)} runs done: {out}")
        else:
            passed.append(f"one plate, {s['transfers']} hops and {len(runs)} runs done by the served robot over TLS "
                          f"in {s['elapsed_s']:.1f} s")
        plate_at = status()["custody"]["plate_at"]
        if plate_at != "none":
            failures.append(f"the plate should be discarded by custody, it is at {plate_at}")

        code, out = master("--ca-file", f"{work}/rogue-ca.crt", "--cert-file", f"{work}/master.crt",
                           "--key-file", f"{work}/master.key", timeout=6)
        if code != 1 or out.get("summary", {}).get("broker_connects") != 0:
            failures.append(f"a master trusting another CA must not connect: exit {code}, {out.get('summary')}")
        else:
            passed.append("a master trusting another CA: no connection, exit 1")
        code, out = master("--ca-file", f"{work}/ca.crt", timeout=6)
        if code != 1 or out.get("summary", {}).get("broker_connects") != 0:
            failures.append(f"a master without a certificate must not connect: exit {code}, {out.get('summary')}")
        else:
            passed.append("a master without a certificate of its own: refused by the broker, exit 1")

        plain = mqtt.Client(client_id="plain-client")
        connected = []
        plain.on_connect = lambda c, u, f, rc: connected.append(rc)
        try:
            plain.connect("127.0.0.1", port, keepalive=2)
            plain.loop_start()
            time.sleep(2)
            plain.loop_stop()
        except OSError:
            pass
        if 0 in connected:
            failures.append("plain MQTT got a session on the TLS port")
        else:
            passed.append("plain MQTT on the TLS port: no session")

        serve.send_signal(signal.SIGTERM)
        if serve.wait(60) != 0:
            failures.append("serve did not exit 0 on SIGTERM")
    finally:
        if serve.poll() is None:
            serve.kill()
        broker.terminate()
        broker.wait(10)
    for p in passed:
        print("ok:", p)
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
