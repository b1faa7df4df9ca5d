#!/usr/bin/python3
"""`platehand fleet --listen`: the master control's API and status page, with two
agv_wire_peer robots on Debian's mosquitto (as fleet_peer_test.py) and the page in
Debian's headless chromium.

- while the batch runs, GET /api/v1/status has both robots, every transfer with its phase
  and times, the reservations (never one station to two robots), counts, the broker link
  and the decisions;
- once every transfer has ended (--linger keeps the page up), the times are consistent
  (assigned <= picked <= dropped <= ended, the run between drop and end), and the page's
  DOM shows both robots, every transfer done and one Gantt bar per transfer; a screenshot
  is kept;
- SIGINT while the page lingers ends it, and the exit is still the transfers' (0).

usage: fleet_page_test.py PLATEHAND AGV_WIRE_PEER OUT_DIR
"""
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent / "drivers" / "vda5050"))
from mqtt_peer_test import Broker, free_port  # noqa: E402


def get(url):
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.read().decode()


def main():
    platehand, agv_binary, out_dir = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
    out_dir.mkdir(parents=True, exist_ok=True)
    work = tempfile.mkdtemp(prefix="fleet-page-")
    broker = Broker(work, free_port())
    broker.start()
    uri = f"tcp://127.0.0.1:{broker.port}"
    stations = "storage,pipetting_station,plate_sealer,plate_reader,discard"
    agvs = [subprocess.Popen([agv_binary, uri, r, "0.8", "2", stations]) for r in ("r1", "r2")]
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    fleet = subprocess.Popen([platehand, "fleet", "--broker", uri, "--robots", "r1,r2", "--plates", "2", "--timeout", "150",
                              "--listen", f"127.0.0.1:{port}", "--linger", "120", "--json"], stdout=subprocess.PIPE, text=True)
    failures, passed = [], []
    try:
        deadline, seen_running, st = time.monotonic() + 150, False, None
        while time.monotonic() < deadline:
            try:
                st = json.loads(get(base + "/api/v1/status"))
            except OSError:
                time.sleep(0.1)
                continue
            for key in ("robots", "transfers", "reservations", "counts", "link", "notes", "now_s", "ended"):
                if key not in st:
                    failures.append(f"status lacks {key}: {sorted(st)}")
            stations_held = [r["station"] for r in st["reservations"]]
            for s in set(stations_held):
                if len({r["robot"] for r in st["reservations"] if r["station"] == s}) > 1:
                    failures.append(f"{s} reserved to two robots: {st['reservations']}")
            seen_running |= any(t["phase"] in ("assigned", "picked") for t in st["transfers"])
            if st["ended"]:
                break
            time.sleep(0.2)
        if failures:
            raise RuntimeError("; ".join(failures[:3]))
        if not (st and st["ended"] and seen_running):
            raise RuntimeError(f"the batch did not run to its end through the API: {st and st['counts']}")
        if st["counts"] != {"done": 8} or len(st["robots"]) != 2 or not st["link"]["connected"] or not st["notes"]:
            failures.append(f"the ended status: counts {st['counts']}, robots {st['robots']}, link {st['link']}")
        for t in st["transfers"]:
            times = [t["assigned_s"], t["picked_s"], t["dropped_s"], t["ended_s"]]
            if not (0 < times[0] <= times[1] <= times[2] <= times[3]):
                failures.append(f"transfer {t['id']} times out of order: {times}")
        passed.append(f"API: 2 robots, 8 transfers done with their times, {len(st['notes'])} decisions, "
                      f"no station reserved to two robots")

        page = get(base + "/")
        if "platehand fleet" not in page or "/api/v1/status" not in page:
            failures.append("GET / is not the fleet's page")
        chromium = next((c for c in ("/usr/bin/chromium", "/usr/bin/chromium-browser") if os.path.exists(c)), None)
        if not chromium:
            raise RuntimeError("Debian's chromium is not installed (tools/setup installs it)")
        common = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars",
                  "--user-data-dir=" + tempfile.mkdtemp(dir=work), "--virtual-time-budget=4000"]
        dom = subprocess.run(common + ["--window-size=1280,900", "--dump-dom", base + "/"], capture_output=True, text=True,
                             timeout=120).stdout
        bars = re.search(r'id="gantt"[^>]*data-bars="(\d+)"', dom) or re.search(r'data-bars="(\d+)"[^>]*id="gantt"', dom)
        if not bars or int(bars.group(1)) != 8:
            failures.append(f"the Gantt chart should draw 8 bars: {bars and bars.group(1)}")
        done_cells = dom.count('class="phase-done"')
        if done_cells != 8:
            failures.append(f"the transfers table should show 8 done, shows {done_cells}")
        for want in ("r1", "r2", "every transfer has ended", "8 transfers: 8 done", "connected"):
            if want not in dom:
                failures.append(f"the page's DOM lacks {want!r}")
        shot = out_dir / "fleet_page.png"
        subprocess.run(common + ["--window-size=1280,900", f"--screenshot={shot}", base + "/"], capture_output=True, timeout=120)
        if not shot.exists() or shot.stat().st_size < 10000:
            failures.append(f"no screenshot at {shot}")
        passed.append(f"page in chromium: both robots, 8 transfers done, 8 Gantt bars; screenshot {shot}")

        fleet.send_signal(signal.SIGINT)
        out, _ = fleet.communicate(timeout=30)
        result = json.loads(out)
        if fleet.returncode != 0 or result["summary"]["stopped_by_signal"] != 0:
            failures.append(f"SIGINT while lingering: exit {fleet.returncode}, {result['summary']}")
        else:
            passed.append("SIGINT while the page lingers: exit 0, the transfers' outcome")
    finally:
        if fleet.poll() is None:
            fleet.kill()
        for p in agvs:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        broker.stop()
    for p in passed:
        print("ok:", p)
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
