"""Load the HTML report in headless Chromium and check what a reader sees.

    .venv/bin/python tests/browser/check_report.py [results/ci/report/report.html]

Installs Chromium from the distribution's packages when it is missing
(`apt-get install -y chromium`, as root), opens the page, and fails
(exit 1) on any console error or uncaught exception, on an image that did
not load, on a claim of claims.json without its row in the claims table
(which must come first), on a figure of figures/ not on the page, or on a
dataset of metrics.json without its section. It saves a full-page
screenshot next to the report (report.png). Exit 2: it could not run.

Chromium is driven through its DevTools protocol over a pipe
(`--remote-debugging-pipe`: JSON messages, each ended by a NUL byte), the
protocol Chromium's own tools and WebDriver are built on; the client
below needs nothing beyond the standard library, and no driver binary
whose version must match the browser's.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
WIDTH = 1400
TIMEOUT_S = 60.0

# what the page is asked once it has loaded; the answer is checked in Python
PAGE_FACTS = """JSON.stringify({
  title: document.title,
  firstSection: (document.querySelector("main section") || {}).id || null,
  claimRows: [...document.querySelectorAll("#claims .claims-summary tbody tr")].map(
      tr => (tr.querySelector("td a") || tr.querySelector("td")).textContent.trim()),
  datasetSections: [...document.querySelectorAll("section.dataset")].map(
      s => s.querySelector("h2").textContent.trim()),
  images: [...document.images].map(img => ({alt: img.alt, complete: img.complete,
      naturalWidth: img.naturalWidth})),
  height: document.documentElement.scrollHeight,
})"""


class ChromiumPipe:
    """A headless Chromium and a DevTools session on one page of it."""

    def __init__(self, binary: str, profile: Path, log: Path):
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # the protocol's fixed descriptors: the browser reads fd 3, writes fd 4
        # copies numbered above 4, so that wiring fd 3 cannot overwrite the source of fd 4
        keep = (os.dup(to_browser_r), os.dup(from_browser_w))

        def wire():
            os.dup2(keep[0], 3)
            os.dup2(keep[1], 4)

        args = [
            binary,
            "--headless",
            "--remote-debugging-pipe",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--no-default-browser-check",
            "--hide-scrollbars",
            "--disable-extensions",
            f"--user-data-dir={profile}",
            f"--window-size={WIDTH},1000",
            "about:blank",
        ]
        with open(log, "wb") as err:
            self.proc = subprocess.Popen(
                args, stdin=subprocess.DEVNULL, stdout=err, stderr=err, preexec_fn=wire, close_fds=False
            )
        for fd in (to_browser_r, from_browser_w) + keep:
            os.close(fd)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []
        self.session = None

    def close(self) -> None:
        try:
            self.call("Browser.close", timeout=5)
        except (RuntimeError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_browser)
        os.close(self._from_browser)

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise RuntimeError("Chromium did not answer in time")
            ready, _, _ = select.select([self._from_browser], [], [], left)
            if ready:
                chunk = os.read(self._from_browser, 1 << 20)
                if not chunk:
                    raise RuntimeError("Chromium closed the DevTools pipe")
                self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, params: dict | None = None, timeout: float = TIMEOUT_S, browser: bool = False) -> dict:
        """Send one command (to the page's session unless `browser`) and
        return its result; events that arrive meanwhile are kept."""
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if self.session and not browser:
            msg["sessionId"] = self.session
        os.write(self._to_browser, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error'].get('message')}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, event: str, timeout: float = TIMEOUT_S) -> dict:
        """The first event named `event`, kept or still to come."""
        for e in self.events:
            if e.get("method") == event:
                return e
        deadline = time.monotonic() + timeout
        while True:
            e = self._read_message(deadline)
            self.events.append(e)
            if e.get("method") == event:
                return e

    def open_page(self) -> None:
        """A new page with the Page, Runtime and Log domains on."""
        target = self.call("Target.createTarget", {"url": "about:blank"}, browser=True)["targetId"]
        self.session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True}, browser=True)[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable")

    def evaluate(self, expression: str):
        out = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True})
        if "exceptionDetails" in out:
            raise RuntimeError(f"page script failed: {out['exceptionDetails'].get('text')}")
        return out["result"]["value"]


def find_chromium(install: bool) -> str | None:
    """The Chromium binary; installed from Debian's packages first when it
    is missing and this is root with apt-get."""
    found = next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)
    if found or not install or os.geteuid() != 0 or not shutil.which("apt-get"):
        return found
    env = os.environ | {"DEBIAN_FRONTEND": "noninteractive"}
    print("installing chromium (apt-get install -y chromium)", flush=True)
    subprocess.run(["apt-get", "update", "-qq"], check=True, env=env)
    subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], check=True, env=env)
    return shutil.which("chromium")


def console_errors(events: list[dict]) -> list[str]:
    """Console errors, uncaught exceptions and error log entries among the page's events."""
    out = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append(
                "console."
                + p["type"]
                + ": "
                + " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", []))
            )
        elif method == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            out.append("uncaught: " + (d.get("exception", {}).get("description") or d.get("text", "")))
        elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            out.append(f"log: {p['entry'].get('text')} {p['entry'].get('url', '')}".strip())
    return out


def expected(report: Path) -> dict:
    """What the page must show, from the files beside it."""
    metrics = json.loads((report.parent / "metrics.json").read_text())
    claims = json.loads((report.parent / "claims.json").read_text())
    return {
        "claims": [c["id"] for c in claims],
        "datasets": sorted({k.split(".")[0] for k in metrics} - {"claims"}),
        "figures": sorted(p.name for p in (report.parent / "figures").glob("*.png")),
    }


def problems(facts: dict, want: dict, errors: list[str]) -> list[str]:
    """Every way the loaded page falls short of `want`."""
    out = [f"console error: {e}" for e in errors]
    if not facts["title"]:
        out.append("the page has no title")
    if facts["firstSection"] != "claims":
        out.append(f"the first section is {facts['firstSection']!r}, not the claims table")
    missing = [c for c in want["claims"] if c not in facts["claimRows"]]
    if missing or not facts["claimRows"]:
        out.append(f"claims without a row in the claims table: {missing or want['claims']}")
    missing = [d for d in want["datasets"] if d not in facts["datasetSections"]]
    if missing:
        out.append(f"datasets without a section: {missing}")
    broken = [i["alt"] for i in facts["images"] if not i["complete"] or i["naturalWidth"] <= 0]
    if broken:
        out.append(f"images that did not load: {broken}")
    if len(facts["images"]) < len(want["figures"]):
        out.append(f"{len(facts['images'])} images on the page, {len(want['figures'])} figures in figures/")
    return out


def screenshot(browser: ChromiumPipe, height: int, path: Path) -> None:
    """The whole page, WIDTH pixels wide, as a PNG."""
    browser.call(
        "Emulation.setDeviceMetricsOverride",
        {"width": WIDTH, "height": max(height, 600), "deviceScaleFactor": 1, "mobile": False},
    )
    shot = browser.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True})
    path.write_bytes(base64.b64decode(shot["data"]))


def check(report: Path, binary: str, shot: Path) -> list[str]:
    """Load `report`, return its problems, save the screenshot."""
    with tempfile.TemporaryDirectory(prefix="check_report_") as tmp:
        browser = ChromiumPipe(binary, Path(tmp) / "profile", Path(tmp) / "chromium.log")
        try:
            browser.open_page()
            browser.call("Page.navigate", {"url": report.resolve().as_uri()})
            browser.wait_for("Page.loadEventFired")
            facts = json.loads(browser.evaluate(PAGE_FACTS))
            screenshot(browser, facts["height"], shot)
            # errors logged late (an image decoded after load) have arrived by the screenshot's reply
            return problems(facts, expected(report), console_errors(browser.events))
        finally:
            browser.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", nargs="?", type=Path, default=Path("results/ci/report/report.html"))
    ap.add_argument("--screenshot", type=Path, help="where the PNG goes (default: report.png beside the report)")
    ap.add_argument("--no-install", action="store_true", help="do not apt-get install chromium when missing")
    args = ap.parse_args(argv)
    if not args.report.is_file():
        print(f"error: {args.report}: no such report (make ci-report writes it)", file=sys.stderr)
        return 2
    binary = find_chromium(install=not args.no_install)
    if binary is None:
        print("error: no chromium on PATH, and it can be installed only as root with apt-get", file=sys.stderr)
        return 2
    shot = args.screenshot or args.report.with_name("report.png")
    try:
        found = check(args.report, binary, shot)
    except (RuntimeError, OSError, json.JSONDecodeError) as exc:
        print(f"error: {binary}: {exc}", file=sys.stderr)
        return 2
    for p in found:
        print(f"FAIL {p}")
    print(
        f"{'browser check failed' if found else 'browser check passed'}: {args.report} "
        f"({len(found)} problems); screenshot {shot}"
    )
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
