"""serve_test.py's status-page case: the page in headless Chromium, laid out by the boxes
the browser gives each element."""
import json
import re
import os
import subprocess
import tempfile

from serve_harness import *  # noqa: F401,F403 (the harness's arguments and helpers)


def page_layout(chromium, url, width, height):
    """The page's own measurements (?layout) in headless Chromium with a viewport of
    width x height: the window is sized so the page itself gets that viewport."""
    def measure(window_h):
        common = [chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars",
                  "--user-data-dir=" + tempfile.mkdtemp(dir=WORK), "--timeout=3000", "--window-size=%d,%d" % (width, window_h)]
        dom = subprocess.run(common + ["--dump-dom", url + "/?layout"], capture_output=True, text=True, timeout=120).stdout
        m = re.search(r'<pre id="layout"[^>]*>([^<]*)</pre>', dom)
        if not m:
            fail("the status page wrote no layout report at %dx%d:\n%s" % (width, height, dom[:2000]))
        import html
        return json.loads(html.unescape(m.group(1))), common
    first, _ = measure(height)
    chrome = height - first["viewport"]["h"]  # what the browser's own frame takes
    layout, common = measure(height + chrome) if chrome else (first, None)
    return layout


def check_layout(layout, width, height, one_screen):
    cards = layout["cards"]
    if layout["viewport"]["w"] != width:
        fail("viewport %s, expected width %d" % (layout["viewport"], width))
    for i, a in enumerate(cards):
        if a["clipped"]:
            fail("%s is clipped at %dx%d: %s" % (a["id"], width, height, a))
        if a["x"] < 0 or a["x"] + a["w"] > width + 0.5:
            fail("%s is outside the %d px wide viewport: %s" % (a["id"], width, a))
        for b in cards[i + 1:]:
            if a["x"] < b["x"] + b["w"] - 0.5 and b["x"] < a["x"] + a["w"] - 0.5 and \
                    a["y"] < b["y"] + b["h"] - 0.5 and b["y"] < a["y"] + a["h"] - 0.5:
                fail("%s and %s overlap at %dx%d" % (a["id"], b["id"], width, height))
    if one_screen:
        low = max(c["y"] + c["h"] for c in cards)
        if low > layout["viewport"]["h"] or layout["scroll_height"] > layout["viewport"]["h"]:
            fail("at %dx%d the cards end at %d px (page %d px): the operator has to scroll" %
                 (width, height, low, layout["scroll_height"]))
        # The top row is full: the three columns each hold a card there.
        top = [c for c in cards if c["y"] < min(c2["y"] for c2 in cards) + 1]
        if len(top) < 3:
            fail("the top row holds %d cards at %dx%d: %s" % (len(top), width, height, [c["id"] for c in top]))
    if layout["clipped_cells"]:
        fail("table cells cut off at %dx%d: %s" % (width, height, layout["clipped_cells"]))
    if layout["label_overlaps"]:
        fail("map labels over the instrument boxes at %dx%d: %s" % (width, height, layout["label_overlaps"]))
    if not layout["robot_drawn"]:
        fail("the map does not show the robot at %dx%d" % (width, height))


def case_page():
    state = fresh("page-state")
    svc = Service(state)
    svc.wait_up()
    code, text = svc.request("POST", "/api/v1/jobs", {"protocol": "cmc"})
    job_id = json.loads(text)["id"]
    if wait_job(svc, job_id)["state"] != "done":
        fail("the CMC job did not complete")
    chromium = next((c for c in ("/usr/bin/chromium", "/usr/bin/chromium-browser") if os.path.exists(c)), None)
    if not chromium:
        fail("Debian's chromium is not installed (tools/setup installs it)")
    shot = os.path.join(WORK, "status_page.png")
    common = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars",
              "--user-data-dir=" + tempfile.mkdtemp(dir=WORK), "--timeout=3000"]
    dom = subprocess.run(common + ["--dump-dom", svc.url + "/"], capture_output=True, text=True, timeout=120).stdout
    subprocess.run(common + ["--window-size=1280,800", "--screenshot=" + shot, svc.url + "/"], capture_output=True,
                   timeout=120)
    subprocess.run(common + ["--window-size=800,1280", "--screenshot=" + os.path.join(WORK, "status_page_tablet.png"),
                             svc.url + "/"], capture_output=True, timeout=120)
    for want in ('id="station">discard', 'id="fsm">Idle', "success", "picked", "plate_reader", 'id="state" class="idle"'):
        if want not in dom:
            fail("status page DOM lacks %r:\n%s" % (want, dom[:3000]))
    if not os.path.exists(shot) or os.path.getsize(shot) < 10000:
        fail("no screenshot at %s" % shot)
    # Laid out by the boxes the browser gives each element: at 1280x800 everything on one
    # screen, no card over another, nothing cut off, no map label over a box; at 800 px
    # wide one column that fits its width.
    check_layout(page_layout(chromium, svc.url, 1280, 800), 1280, 800, one_screen=True)
    check_layout(page_layout(chromium, svc.url, 800, 1280), 800, 1280, one_screen=False)
    # A batch: every plate's place on the page, still on one screen.
    code, text = svc.request("POST", "/api/v1/jobs", {"batch": 2})
    if code != 202:
        fail("POST a batch job: %s %s" % (code, text))
    batch_id = json.loads(text)["id"]
    if wait_job(svc, batch_id)["state"] != "done":
        fail("the batch job did not complete")
    dom = subprocess.run(common + ["--dump-dom", svc.url + "/"], capture_output=True, text=True, timeout=120).stdout
    for want in ("batch " + batch_id + " (dispatch, done)", "P001 done at discard[0]", "P002 done at discard[1]"):
        if want not in dom:
            fail("status page DOM lacks %r after the batch:\n%s" % (want, dom[:3000]))
    check_layout(page_layout(chromium, svc.url, 1280, 800), 1280, 800, one_screen=True)
    svc.stop()
    # After a restart the robot is still drawn where it last was.
    svc2 = Service(state)
    svc2.wait_up()
    check_layout(page_layout(chromium, svc2.url, 1280, 800), 1280, 800, one_screen=True)
    svc2.stop()
    print("page: DOM shows the station, state and step outcomes, and a batch's plates; laid out on one 1280x800 screen and "
          "in one column at 800 px, checked by element boxes; screenshot %s" % shot)
