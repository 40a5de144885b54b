#!/usr/bin/env python3
"""Looks at spacehil logs and the live view in a real viewer: Lichtblick's web build, opened
headless in Chromium (Playwright), with the shipped layout; writes screenshots and the
viewer's own alerts and log-panel text for a person to read.

Not part of the test suite (it needs a Lichtblick build and a browser). Once:

    build Lichtblick from its source (`yarn install`, then `yarn web:build:dev`: web/.webpack)
    apt install chromium; python3 -m venv /tmp/pw && /tmp/pw/bin/pip install playwright

Then, with the logs made by `spacehil run ... --log`:

    /tmp/pw/bin/python scripts/lichtblick_check.py --dist LICHTBLICK/web/.webpack \\
        --out viewer_shots run.mcap grasp.mcap
    /tmp/pw/bin/python scripts/lichtblick_check.py --dist LICHTBLICK/web/.webpack \\
        --out viewer_shots --live "target/release/spacehil run config/scenarios/motion_sync.toml \\
        --realtime --duration 30 --live 8765 --live-wait-s 120"

Each log is served over HTTP with Range requests (as a viewer reads a remote file), opened
with `ds=remote-file` and the layout from `layoutUrl`; the screenshots are taken after load,
after seeking and after playing. A live run is opened with `ds=foxglove-websocket`.
"""

import argparse
import http.server
import os
import re
import shlex
import socketserver
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAYOUT = os.path.join(ROOT, "config", "foxglove", "spacehil.json")


class RangeHandler(http.server.SimpleHTTPRequestHandler):
    """Static files with `Range: bytes=a-b` answered 206 (what a remote-file viewer needs),
    `/layout.json` the shipped layout, `/logs/NAME` the logs given."""

    logs = {}
    dist = "."

    def log_message(self, *args):
        pass

    def translate_path(self, path):
        path = path.split("?", 1)[0]
        if path == "/layout.json":
            return LAYOUT
        if path.startswith("/logs/"):
            return self.logs.get(path[len("/logs/"):], "/nonexistent")
        rel = path.lstrip("/") or "index.html"
        full = os.path.join(self.dist, rel)
        return full if os.path.exists(full) else os.path.join(self.dist, "index.html")

    def end_headers(self):
        self.send_header("Access-Control-Allow-Origin", "*")
        self.send_header("Accept-Ranges", "bytes")
        super().end_headers()

    def do_GET(self):
        rng = self.headers.get("Range")
        path = self.translate_path(self.path)
        if not rng or not os.path.isfile(path):
            return super().do_GET()
        size = os.path.getsize(path)
        a, _, b = rng.replace("bytes=", "").partition("-")
        start = int(a) if a else max(0, size - int(b))
        end = min(int(b), size - 1) if (a and b) else size - 1
        with open(path, "rb") as f:
            f.seek(start)
            data = f.read(end - start + 1)
        self.send_response(206)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)


def serve(dist, logs):
    RangeHandler.dist = dist
    RangeHandler.logs = {os.path.basename(p): os.path.abspath(p) for p in logs}
    server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), RangeHandler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, server.server_address[1]


def viewer_text(page):
    """The alerts and problems the viewer shows, and its Log panel's lines."""
    return page.evaluate("() => document.body.innerText")


def shoot(page, out, name):
    path = os.path.join(out, name + ".png")
    page.screenshot(path=path)
    text = viewer_text(page)
    # The Alerts tab of the left sidebar: what the viewer complains of.
    tab = page.get_by_role("tab", name=re.compile("^Alerts"))
    if tab.count() > 0:
        tab.first.click()
        page.wait_for_timeout(500)
        text += "\n== alerts\n" + viewer_text(page)
        page.get_by_role("tab", name="Panel").first.click()
    with open(os.path.join(out, name + ".txt"), "w") as f:
        f.write(text)
    print("  wrote", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dist", required=True, help="Lichtblick's web build (web/.webpack)")
    ap.add_argument("--out", required=True, help="folder for the screenshots")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--live", help="a `spacehil run ... --live PORT` command line to watch")
    ap.add_argument("--live-port", type=int, default=8765)
    ap.add_argument("--wait-s", type=float, default=20.0, help="load time for the viewer")
    ap.add_argument("--seek", action="append", default=[],
                    help="also open each log at this UTC time (2030-01-01T00:00:50Z)")
    ap.add_argument("logs", nargs="*")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    os.makedirs(a.out, exist_ok=True)
    server, port = serve(a.dist, a.logs)
    base = f"http://127.0.0.1:{port}"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=a.chromium, headless=True,
                                    args=["--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
        for log in a.logs:
            name = os.path.splitext(os.path.basename(log))[0]
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            url = (f"{base}/?ds=remote-file&ds.url={base}/logs/{os.path.basename(log)}"
                   f"&layoutUrl={base}/layout.json")
            print(name, url)
            page.goto(url)
            page.wait_for_timeout(a.wait_s * 1000)
            shoot(page, a.out, f"{name}_loaded")
            page.keyboard.press("Space")
            page.wait_for_timeout(8000)
            shoot(page, a.out, f"{name}_playing")
            page.close()
            for at in a.seek:
                page = browser.new_page(viewport={"width": 1600, "height": 1000})
                page.goto(f"{url}&time={at}")
                page.wait_for_timeout(a.wait_s * 1000)
                shoot(page, a.out, f"{name}_at_{at.replace(':', '')}")
                page.close()
        if a.live:
            run = subprocess.Popen(shlex.split(a.live), stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            url = (f"{base}/?ds=foxglove-websocket&ds.url=ws://127.0.0.1:{a.live_port}"
                   f"&layoutUrl={base}/layout.json")
            print("live", url)
            page.goto(url)
            for i, wait in enumerate([12, 8, 8]):
                page.wait_for_timeout(wait * 1000)
                shoot(page, a.out, f"live_{i}")
            out, _ = run.communicate(timeout=600)
            page.wait_for_timeout(2000)
            shoot(page, a.out, "live_end")
            print(out[-600:])
        browser.close()
    server.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
