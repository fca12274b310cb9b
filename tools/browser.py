"""A headless Chromium driven over the DevTools protocol, to photograph a web page (the
Rerun web viewer) as a user would see it: README screenshots and the browser test.

``HeadlessBrowser(url)`` starts Debian's ``chromium`` with software rendering
(SwiftShader) and ``--remote-debugging-pipe``: DevTools messages are JSON, NUL-terminated,
written to the browser's fd 3 and read from its fd 4, so the standard library is the
whole client (no websocket package, no open debugging port). ``screenshot()`` returns the
page as PNG bytes. The viewer needs real time to load and compile (20-40 s on 2 idle
cores; ``../shared/reference/viewer.md``): take screenshots until the picture shows what
you wait for (``tests/test_web_viewer.py``).

    python -m tools.browser URL OUT.png [--wait SECONDS] [--size 1600x1000]
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """The first Chromium-family browser on PATH (``$CHROMIUM`` first, when set)."""
    for name in filter(None, (os.environ.get("CHROMIUM"), *BROWSERS)):
        found = shutil.which(name)
        if found:
            return found
    return None


class HeadlessBrowser:
    """One headless Chromium showing ``url`` (a context manager)."""

    def __init__(self, url: str, *, width: int = 1600, height: int = 1000, executable: str | None = None) -> None:
        exe = executable or find_chromium()
        if exe is None:
            raise OSError("no Chromium found (apt-get install chromium, or set CHROMIUM)")
        self._profile = tempfile.mkdtemp(prefix="usv-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()

        def on_fds_3_and_4() -> None:   # in the child, before exec: the DevTools pipe fds
            a, b = os.dup(to_browser_r), os.dup(from_browser_w)
            os.dup2(a, 3)
            os.dup2(b, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        argv = [exe, "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--ignore-gpu-blocklist", "--disable-dev-shm-usage", "--no-first-run", "--no-default-browser-check",
                f"--window-size={width},{height}", f"--user-data-dir={self._profile}", "--remote-debugging-pipe", url]
        self.process = subprocess.Popen(argv, pass_fds=(3, 4), preexec_fn=on_fds_3_and_4,  # noqa: PLW1509
                                        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buf = b""
        self._id = 0
        targets = self._call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self._session = self._call("Target.attachToTarget", {"targetId": page["targetId"], "flatten": True})["sessionId"]

    def _call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_browser, json.dumps(msg).encode() + b"\0")
        while True:
            while b"\0" not in self._buf:
                chunk = os.read(self._from_browser, 1 << 20)
                if not chunk:
                    raise OSError(f"chromium closed the DevTools pipe (exit code {self.process.poll()})")
                self._buf += chunk
            raw, self._buf = self._buf.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise OSError(f"chromium: {method}: {reply['error']}")
                return reply["result"]

    def screenshot(self) -> bytes:
        """The page now, as PNG bytes."""
        return base64.b64decode(self._call("Page.captureScreenshot", {"format": "png"}, self._session)["data"])

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for fd in (self._to_browser, self._from_browser):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> "HeadlessBrowser":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def main(argv: list[str] | None = None) -> int:
    """A screenshot of a page; a bad argument, no Chromium or a browser that fails is one
    line and exit 2."""
    p = argparse.ArgumentParser(prog="python -m tools.browser", description=__doc__.split("\n\n")[0])
    p.add_argument("url")
    p.add_argument("out", type=Path)
    p.add_argument("--wait", type=float, default=60.0, help="seconds to let the page load before the screenshot")
    p.add_argument("--size", default="1600x1000", help="window WIDTHxHEIGHT")
    args = p.parse_args(argv)
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
        if not (0 < width <= 16384 and 0 < height <= 16384):
            raise ValueError
    except ValueError:
        p.error(f"--size must be WIDTHxHEIGHT in pixels (e.g. 1600x1000), got {args.size!r}")
    if not (args.wait >= 0 and args.wait < float("inf")):
        p.error(f"--wait must be a number of seconds >= 0, got {args.wait:g}")
    try:
        with HeadlessBrowser(args.url, width=width, height=height) as browser:
            time.sleep(args.wait)
            png = browser.screenshot()
        args.out.write_bytes(png)
    except (OSError, RuntimeError, ValueError) as exc:
        print(f"python -m tools.browser: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(args.out, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
