"""The Rerun web viewer on an address of our choosing, and the addresses a port listens on.

rerun-sdk 0.41's ``rr.serve_web_viewer`` has no bind address: it listens on 0.0.0.0 (every
interface). The ``rerun`` command line tool has ``--bind``, so :class:`WebViewerServer` runs
``rerun --serve-web --bind IP --web-viewer-port PORT GRPC_URL`` (the web viewer only: it
serves the viewer's HTML and Wasm, which connects to the gRPC server at ``GRPC_URL``) as a
child process and stops it on :meth:`WebViewerServer.stop`. :func:`listening_addresses` reads
``/proc/net/tcp`` and ``/proc/net/tcp6`` so a log line can say what is actually bound.
"""

from __future__ import annotations

import ipaddress
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

_LISTEN = "0A"  # TCP state LISTEN in /proc/net/tcp
_START_TIMEOUT_S = 20.0
_STOP_TIMEOUT_S = 5.0


def _address(hex_ip: str) -> str:
    raw = bytes.fromhex(hex_ip)
    if len(raw) == 4:
        return str(ipaddress.IPv4Address(raw[::-1]))
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
    return str(ipaddress.IPv6Address(words))


def listening_addresses(port: int, proc_net: Path = Path("/proc/net")) -> list[str]:
    """The local addresses with a TCP socket listening on ``port`` (``0.0.0.0`` / ``::`` =
    every interface), from ``/proc/net/tcp`` and ``tcp6``; empty if none (or no /proc)."""
    found = []
    for name in ("tcp", "tcp6"):
        try:
            lines = (proc_net / name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            hex_ip, _, hex_port = fields[1].partition(":")
            if fields[3] == _LISTEN and int(hex_port, 16) == port:
                found.append(_address(hex_ip))
    return sorted(set(found))


def rerun_executable() -> str:
    """The ``rerun`` viewer binary: the one shipped with rerun-sdk, else ``rerun`` on PATH."""
    try:
        import rerun_cli

        bundled = Path(rerun_cli.__file__).parent / "rerun"
        if bundled.is_file():
            return str(bundled)
    except ImportError:
        pass
    found = shutil.which("rerun")
    if found is None:
        raise ValueError("the web viewer needs the `rerun` command (rerun-sdk) on PATH")
    return found


class WebViewerServer:
    """The web viewer on ``bind_ip:web_port``, pointed at ``grpc_url``; started at once.

    Raises ``ValueError`` if it is not listening within 20 s (port taken, bad address).
    """

    def __init__(self, grpc_url: str, web_port: int, bind_ip: str = "127.0.0.1"):
        self.web_port = web_port
        host = "127.0.0.1" if bind_ip in ("0.0.0.0", "::", "") else bind_ip
        self.url = f"http://{host}:{web_port}/?url={grpc_url}"
        command = [
            rerun_executable(),
            "--serve-web",
            "--bind",
            bind_ip,
            "--web-viewer-port",
            str(web_port),
            grpc_url,
        ]
        self._process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # a Ctrl-C to our group is ours to pass on, not its
            env={**os.environ, "RERUN_APP_ONLY": "true"},
        )
        deadline = time.monotonic() + _START_TIMEOUT_S
        while not listening_addresses(web_port):
            if self._process.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise ValueError(
                    f"the web viewer did not start listening on {bind_ip}:{web_port} "
                    "(port in use, or not an address of this machine?)"
                )
            time.sleep(0.05)

    @property
    def bound(self) -> list[str]:
        """``ip:port`` of every socket the web viewer listens on (read from /proc)."""
        return [f"{ip}:{self.web_port}" for ip in listening_addresses(self.web_port)]

    def stop(self) -> None:
        """Stop the viewer's process (SIGTERM, then SIGKILL after 5 s); idempotent."""
        process = self._process
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(_STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
