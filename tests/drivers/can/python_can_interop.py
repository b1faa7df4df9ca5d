#!/usr/bin/python3
"""Interop of platehand's CAN layer with python-can 4.1 (Debian's python3-can).

Run inside tests/tools/in_netns.sh (an isolated loopback) by CTest:
  1. a python-can udp_multicast bus plays a Robotous RFT; `platehand ft` reads it;
  2. python-can receives the frames `platehand gripper` sends and decodes them itself;
  3. python-can's candump log writer and reader agree with ours, both ways.
Exits non-zero with a message on the first disagreement.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

import can
from can.io.canutils import CanutilsLogReader, CanutilsLogWriter

GROUP = "239.74.163.2"
PORT = 43113
SPEC = f"udp:{GROUP}:{PORT}"


def fail(msg):
    print("FAIL:", msg, file=sys.stderr)
    sys.exit(1)


class PythonRft(threading.Thread):
    """A minimal RFT (ids 0x64 / 0x01 0x02) in python-can, streaming a constant wrench."""

    def __init__(self, wrench_raw):
        super().__init__(daemon=True)
        self.bus = can.Bus(interface="udp_multicast", channel=GROUP, port=PORT)
        self.wrench_raw = wrench_raw
        self.stop = False
        self.streaming = False
        self.period = 1e-3
        self.commands = []
        self.sent_samples = 0

    def reply(self, data16):
        self.bus.send(can.Message(arbitration_id=0x01, data=data16[:8], is_extended_id=False))
        self.bus.send(can.Message(arbitration_id=0x02, data=data16[8:], is_extended_id=False))

    def run(self):
        rates = {0: 200, 1: 10, 2: 20, 3: 50, 4: 100, 5: 200, 6: 333, 7: 500, 8: 1000}
        next_t = time.perf_counter()
        while not self.stop:
            msg = self.bus.recv(timeout=0.0002)
            if msg is not None and msg.arbitration_id == 0x64 and len(msg.data) == 8:
                cmd = msg.data[0]
                self.commands.append(cmd)
                if cmd in (1, 2, 3):
                    text = {1: b"PYRFT-60", 2: b"PY-0042", 3: b"PY 4.1"}[cmd]
                    self.reply(bytes([cmd]) + text.ljust(15, b"\0"))
                elif cmd == 0x0F:
                    self.period = 1.0 / rates.get(msg.data[1], 200)
                    self.reply(bytes([cmd, 1, 0]) + bytes(13))
                elif cmd == 0x08:
                    self.reply(bytes([cmd, 1, 0]) + bytes(13))
                elif cmd == 0x0B:
                    self.streaming = True
                elif cmd == 0x0C:
                    self.streaming = False
            now = time.perf_counter()
            if self.streaming and now >= next_t:
                body = b"".join(v.to_bytes(2, "big", signed=True) for v in self.wrench_raw)
                self.reply(bytes([0x0B]) + body + bytes([0, 0, 0]))
                self.sent_samples += 1
                next_t += self.period
                if next_t < now:
                    next_t = now + self.period
        self.bus.shutdown()


def test_ft_reads_a_python_can_rft(platehand):
    raw = [617, -250, 1000, 40, -20, 2]  # 12.34 N, -5 N, 20 N, 0.02, -0.01, 0.001 N m
    device = PythonRft(raw)
    device.start()
    time.sleep(0.2)
    out = subprocess.run([platehand, "ft", "--bus", SPEC, "--seconds", "1.5", "--rate", "500", "--json"],
                         capture_output=True, text=True, timeout=30)
    device.stop = True
    device.join()
    if out.returncode != 0:
        fail(f"platehand ft exited {out.returncode}: {out.stderr}")
    j = json.loads(out.stdout)
    if j["product"] != "PYRFT-60" or j["serial"] != "PY-0042" or j["firmware"] != "PY 4.1":
        fail(f"identity not read: {j}")
    w = j["mean_wrench"]
    expected = {"fx_n": 12.34, "fy_n": -5.0, "fz_n": 20.0, "tx_nm": 0.02, "ty_nm": -0.01, "tz_nm": 0.001}
    for k, v in expected.items():
        if abs(w[k] - v) > 1e-9:
            fail(f"{k}: {w[k]} != {v}")
    if not (300 <= j["rate_hz"] <= 600):
        fail(f"asked 500 Hz, measured {j['rate_hz']}")
    if j["dropped_incomplete"] != 0 or j["orphan_frames"] != 0:
        fail(f"drops on a clean stream: {j}")
    # Every sample that arrived is counted (the sequence's steps), those superseded within
    # one 1 kHz poll apart: the device kept streaming a little before and after the read.
    if not (j["samples"] <= device.sent_samples and j["samples"] >= 0.9 * 1.5 * j["rate_hz"]) or \
            j["samples"] != j["samples_read"] + j["superseded"]:
        fail(f"samples {j['samples']} (read {j['samples_read']}, superseded {j['superseded']}) of {device.sent_samples} sent")
    if 0x0F not in device.commands or 0x0B not in device.commands or device.commands[-1] != 0x0C:
        fail(f"command sequence {device.commands}")
    print(f"ok: ft read the python-can RFT at {j['rate_hz']:.0f} Hz, wrench exact")


def test_python_can_decodes_our_gripper_frames(platehand):
    listener = can.Bus(interface="udp_multicast", channel=GROUP, port=PORT)
    device = subprocess.Popen([platehand, "sim", "can-device", "--bus", SPEC, "--device", "gripper", "--node", "4",
                               "--object-mm", "85.48", "--seconds", "8"], stderr=subprocess.DEVNULL)
    time.sleep(0.3)
    out = subprocess.run([platehand, "gripper", "--bus", SPEC, "--node", "4", "--close", "--force", "30", "--json"],
                         capture_output=True, text=True, timeout=30)
    frames = []
    while True:
        m = listener.recv(timeout=0.2)
        if m is None:
            break
        frames.append(m)
    device.terminate()
    device.wait()
    listener.shutdown()
    if out.returncode != 0:
        fail(f"platehand gripper exited {out.returncode}: {out.stdout} {out.stderr}")
    j = json.loads(out.stdout)
    if j["outcome"] != "gripped" or abs(j["width_mm"] - 85.48) > 0.2:
        fail(f"gripper outcome {j}")
    # Our frames, decoded by python-can's Message and plain CiA 301/402 arithmetic here.
    nmt = [m for m in frames if m.arbitration_id == 0x000]
    if not any(list(m.data) == [0x80, 4] for m in nmt) or not any(list(m.data) == [0x01, 4] for m in nmt):
        fail(f"NMT pre-operational and start to node 4 not seen: {[list(m.data) for m in nmt]}")
    sdo = [m for m in frames if m.arbitration_id == 0x604 and m.dlc == 8]
    writes = {(m.data[1] | m.data[2] << 8, m.data[3]): int.from_bytes(m.data[4:8], "little") for m in sdo if m.data[0] & 0xE0 == 0x20}
    if writes.get((0x6060, 0)) != 1:
        fail(f"profile position mode (0x6060 = 1) not written: {writes}")
    if writes.get((0x1017, 0)) != 50:
        fail(f"heartbeat 0x1017 = 50 ms not written: {writes}")
    if writes.get((0x1600, 1)) != 0x60400010 or writes.get((0x1600, 2)) != 0x607A0020:
        fail(f"RPDO1 mapping controlword + target position not written: {writes}")
    rpdo1 = [m for m in frames if m.arbitration_id == 0x204]
    words = [m.data[0] | m.data[1] << 8 for m in rpdo1 if m.dlc == 6]
    for cw in (0x0006, 0x0007, 0x000F):
        if cw not in words:
            fail(f"controlword {cw:#06x} not sent: {[hex(w) for w in words]}")
    set_points = [m for m in rpdo1 if m.dlc == 6 and (m.data[0] | m.data[1] << 8) & 0x10]
    if not set_points or int.from_bytes(set_points[-1].data[2:6], "little", signed=True) != 0:
        fail("no new set-point (bit 4) with target 0 counts")
    rpdo2 = [m for m in frames if m.arbitration_id == 0x304 and m.dlc == 6]
    if not rpdo2 or int.from_bytes(rpdo2[-1].data[0:2], "little") != round(30 / 140 * 1000):
        fail("RPDO2 max torque for 30 N (214 per mille) not sent")
    print(f"ok: python-can decoded {len(frames)} frames of the gripper bring-up and grip")


def test_logs_agree_both_ways(platehand):
    msgs = [can.Message(timestamp=1000.0 + i * 0.001, arbitration_id=0x100 + i, data=bytes([i, 255 - i, 7]),
                        is_extended_id=False, channel="vcan0") for i in range(20)]
    msgs.append(can.Message(timestamp=1000.5, arbitration_id=0x1ABCDE0, data=b"\x01\x02", is_extended_id=True,
                            channel="vcan0"))
    msgs.append(can.Message(timestamp=1000.6, arbitration_id=0x701, is_remote_frame=True, dlc=1, is_extended_id=False,
                            channel="vcan0"))
    with tempfile.TemporaryDirectory() as d:
        theirs = os.path.join(d, "python.log")
        with CanutilsLogWriter(theirs) as w:
            for m in msgs:
                w.on_message_received(m)
        ours = os.path.join(d, "ours.log")
        out = subprocess.run([platehand, "can", "dump", "--bus", f"log:{theirs}:fast", "--record", ours, "--json"],
                             capture_output=True, text=True, timeout=30)
        if out.returncode != 0:
            fail(f"can dump of a python-can log exited {out.returncode}: {out.stderr}")
        got = [json.loads(line) for line in out.stdout.splitlines()]
        if len(got) != len(msgs):
            fail(f"read {len(got)} of {len(msgs)} frames from the python-can log")
        for g, m in zip(got, msgs):
            if g["id"] != m.arbitration_id or g["extended"] != m.is_extended_id or g["remote"] != m.is_remote_frame:
                fail(f"frame mismatch {g} vs {m}")
            if not m.is_remote_frame and bytes(g["data"]) != bytes(m.data):
                fail(f"data mismatch {g} vs {m}")
            if abs(g["stamp_s"] - m.timestamp) > 1e-6:
                fail(f"timestamp {g['stamp_s']} vs {m.timestamp}")
        back = list(CanutilsLogReader(ours))
        if len(back) != len(msgs):
            fail(f"python-can read {len(back)} of {len(msgs)} frames from our log")
        for b, m in zip(back, msgs):
            if b.arbitration_id != m.arbitration_id or b.is_extended_id != m.is_extended_id or \
               b.is_remote_frame != m.is_remote_frame or (not m.is_remote_frame and bytes(b.data) != bytes(m.data)):
                fail(f"python-can read {b} from our log, wrote {m}")
            if abs(b.timestamp - m.timestamp) > 1e-6:
                fail(f"python-can timestamp {b.timestamp} vs {m.timestamp}")
    print(f"ok: {len(msgs)} frames agree through python-can's log writer -> ours -> python-can's reader")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--platehand", required=True)
    ap.add_argument("--only", choices=["ft", "gripper", "logs"])
    a = ap.parse_args()
    tests = {"ft": test_ft_reads_a_python_can_rft, "gripper": test_python_can_decodes_our_gripper_frames,
             "logs": test_logs_agree_both_ways}
    for name, t in tests.items():
        if a.only in (None, name):
            t(a.platehand)


if __name__ == "__main__":
    main()
