#!/usr/bin/env python3
"""Opens the live dashboard of `surfvib run --live` in headless Chromium.

    python3 scripts/dashboard_check.py --url http://127.0.0.1:8765/ --out shot.png

Starts `chromium --headless` with a DevTools port, loads the page, reads the
page's own data (`window.surfvib`: message counts, the last simulated time,
the last point of each plotted series) twice, --gap seconds apart, and
saves a screenshot. Prints one JSON object: {"first", "second",
"screenshot"}. Exit 1 if Chromium cannot be started or the page not read.
Needs the Debian package chromium and `pip install websockets`.
"""

import argparse
import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

from websockets.sync.client import connect

READ_STATE = """JSON.stringify({
  state: window.surfvib && window.surfvib.state,
  last: window.surfvib && Object.fromEntries(Object.entries(window.surfvib.series)
          .map(([k, s]) => [k, {points: s.length, last: s[s.length - 1]}]))
})"""


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("no chromium on PATH (apt-get install chromium)")


def devtools_url(profile, proc, deadline):
    port_file = os.path.join(profile, "DevToolsActivePort")
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            sys.exit(f"chromium exited ({proc.returncode})")
        if os.path.exists(port_file):
            lines = open(port_file).read().split()
            if len(lines) >= 2:
                return f"ws://127.0.0.1:{lines[0]}{lines[1]}"
        time.sleep(0.1)
    sys.exit("chromium gave no DevTools port")


class Cdp:
    """The DevTools protocol over its WebSocket: one page target."""

    def __init__(self, ws):
        self.ws, self.next = ws, 0

    def call(self, method, params=None, session=None):
        self.next += 1
        msg = {"id": self.next, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        self.ws.send(json.dumps(msg))
        while True:
            r = json.loads(self.ws.recv(timeout=30))
            if r.get("id") == self.next:
                if "error" in r:
                    sys.exit(f"{method}: {r['error']}")
                return r["result"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--url", required=True)
    p.add_argument("--out", required=True, help="screenshot PNG")
    p.add_argument("--gap", type=float, default=2.0, help="s between the two reads")
    a = p.parse_args()
    profile = tempfile.mkdtemp(prefix="surfvib-chromium-")
    proc = subprocess.Popen(
        [chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--remote-debugging-port=0", f"--user-data-dir={profile}", "--window-size=1280,1000",
         "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with connect(devtools_url(profile, proc, time.monotonic() + 30), max_size=None) as ws:
            cdp = Cdp(ws)
            target = cdp.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            session = cdp.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            cdp.call("Page.enable", session=session)
            cdp.call("Page.navigate", {"url": a.url}, session=session)

            def read():
                r = cdp.call("Runtime.evaluate", {"expression": READ_STATE, "returnByValue": True},
                             session=session)
                return json.loads(r["result"]["value"])

            time.sleep(a.gap)
            first = read()
            time.sleep(a.gap)
            second = read()
            shot = cdp.call("Page.captureScreenshot", {"format": "png"}, session=session)
            with open(a.out, "wb") as f:
                f.write(base64.b64decode(shot["data"]))
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)
    print(json.dumps({"first": first, "second": second, "screenshot": a.out}))
    if not (first.get("state") and second.get("state")):
        print(f"the page at {a.url} has no window.surfvib (not the dashboard, or not reachable)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
