#!/usr/bin/env python3
"""Screenshot of the Rerun web viewer in headless Chromium (not run in CI).

    tools/in_env.sh python tools/screenshot_web_viewer.py                  # main job, served
    tools/in_env.sh python tools/screenshot_web_viewer.py --rrd FILE.rrd   # a recording

Default: runs the main job with ``--serve`` (the bridge hosts the gRPC server and the web
viewer) and ``--linger``, waits for HOLD, points headless Chromium at the web viewer, waits
until the viewer has loaded and received the data, saves the screenshot, and stops the main
job with SIGINT (which stops every node). With ``--rrd`` it serves an existing recording
with the Rerun CLI instead (``rerun --serve-web FILE``).

Chromium (Debian: ``apt-get install -y chromium``) is driven over the DevTools protocol on a
pipe (``--remote-debugging-pipe``: no extra Python package, no open debugging port), because
``--screenshot`` with ``--virtual-time-budget`` fires before the viewer's WebAssembly has
loaded. WebGL comes from SwiftShader (``--enable-unsafe-swiftshader``): no GPU needed.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from helix_rerun.web_viewer import rerun_executable

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PNG = ROOT / "docs" / "figures" / "rerun_web_viewer.png"
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--remote-debugging-pipe",
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DevTools:
    """The Chrome DevTools protocol over ``--remote-debugging-pipe`` (fd 3 in, fd 4 out)."""

    def __init__(self, chromium: str, width: int, height: int):
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        self._profile = tempfile.mkdtemp(prefix="helix-chromium-")
        argv = [
            chromium,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={self._profile}",
            f"--window-size={width},{height}",
            "about:blank",
        ]

        def child_fds():
            os.dup2(to_chrome_r, 3)
            os.dup2(from_chrome_w, 4)

        self.process = subprocess.Popen(
            argv,
            pass_fds=(3, 4),
            preexec_fn=child_fds,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._next_id = 0
        self._buffer = b""
        self.session = None

    def _read_message(self, timeout_s: float) -> dict:
        import select

        deadline = time.monotonic() + timeout_s
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_chrome], [], [], left)[0]:
                raise TimeoutError("no answer from Chromium")
            chunk = os.read(self._from_chrome, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed the DevTools pipe")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, timeout_s: float = 30.0, **params) -> dict:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params}
        if self.session and not method.startswith("Target."):
            message["sessionId"] = self.session
        os.write(self._to_chrome, json.dumps(message).encode() + b"\0")
        while True:
            answer = self._read_message(timeout_s)
            if answer.get("id") == self._next_id:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error']}")
                return answer.get("result", {})

    def open_page(self, width: int, height: int) -> None:
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", targetId=page["targetId"], flatten=True)[
            "sessionId"
        ]
        self.call("Page.enable")
        self.call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )

    def evaluate(self, expression: str):
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return result.get("result", {}).get("value")

    def screenshot(self, path: Path) -> None:
        data = self.call("Page.captureScreenshot", timeout_s=60.0, format="png")["data"]
        path.write_bytes(base64.b64decode(data))

    def close(self) -> None:
        try:
            os.killpg(self.process.pid, signal.SIGTERM)
            self.process.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for fd in (self._to_chrome, self._from_chrome):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self._profile, ignore_errors=True)


def start_server(args, web_port: int, grpc_port: int):
    """The process serving the web viewer and the data; returns (process, lines)."""
    lines: list[str] = []
    if args.rrd:
        argv = [
            rerun_executable(),
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(web_port),
            "--port",
            str(grpc_port),
            str(args.rrd),
        ]
        ready = "Hosting a web-viewer"
    else:
        out = Path(tempfile.mkdtemp(prefix="helix-screenshot-"))
        argv = [
            str(ROOT / "bin" / "main_job"),
            "--serve",
            "--web-port",
            str(web_port),
            "--grpc-port",
            str(grpc_port),
            "--linger",
            "600",
            "--out",
            str(out),
            "--no-headless",
            *args.main_job_args,
        ]
        ready = "HOLD reached"
    process = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    threading.Thread(
        target=lambda: lines.extend(line.rstrip() for line in process.stdout), daemon=True
    ).start()
    deadline = time.monotonic() + args.timeout
    while not any(ready in line for line in lines):
        if process.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError("the server did not come up:\n" + "\n".join(lines[-20:]))
        time.sleep(0.2)
    return process, lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--rrd", type=Path, help="serve this recording instead of running the main job"
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_PNG, help="PNG to write")
    parser.add_argument("--width", type=int, default=1600)
    parser.add_argument("--height", type=int, default=900)
    parser.add_argument(
        "--settle",
        type=float,
        default=15.0,
        metavar="S",
        help="seconds to let the viewer receive and lay out the data",
    )
    parser.add_argument("--timeout", type=float, default=180.0, metavar="S")
    parser.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    parser.add_argument("main_job_args", nargs="*", help="after --: extra main job options")
    args = parser.parse_args(argv)
    if not shutil.which(args.chromium):
        print("screenshot: no chromium (Debian: apt-get install -y chromium)", file=sys.stderr)
        return 2
    web_port, grpc_port = free_port(), free_port()
    server, lines = start_server(args, web_port, grpc_port)
    chrome = None
    try:
        url = (
            f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"
        )
        chrome = DevTools(args.chromium, args.width, args.height)
        chrome.open_page(args.width, args.height)
        chrome.call("Page.navigate", url=url)
        deadline = time.monotonic() + args.timeout
        # the viewer is up once the loading screen is gone and its canvas is there
        while not chrome.evaluate(
            "!!document.querySelector('canvas') && !document.body.innerText.includes('Loading')"
        ):
            if time.monotonic() > deadline:
                raise RuntimeError("the web viewer did not load")
            time.sleep(0.5)
        time.sleep(args.settle)  # data streams in and the views lay out; a script, not a test
        args.out.parent.mkdir(parents=True, exist_ok=True)
        chrome.screenshot(args.out)
        print(f"screenshot: {args.out} ({url})")
    finally:
        if chrome is not None:
            chrome.close()
        server.send_signal(signal.SIGINT)  # the main job stops its nodes on SIGINT
        try:
            server.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait(10)
    return 0


if __name__ == "__main__":
    sys.exit(main())
