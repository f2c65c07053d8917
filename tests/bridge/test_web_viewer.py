"""The web viewer listens where it is told (localhost by default), read back from the kernel's
socket table; /proc/net/tcp parsing on a known table."""

from __future__ import annotations

import socket
import urllib.request

import pytest

from helix_rerun.web_viewer import WebViewerServer, listening_addresses

GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_listening_addresses_reads_proc_net_tcp(tmp_path):
    header = "  sl  local_address rem_address   st tx_queue rx_queue\n"
    (tmp_path / "tcp").write_text(
        header
        + "   0: 0100007F:2382 00000000:0000 0A 00000000:00000000\n"  # 127.0.0.1:9090 LISTEN
        + "   1: 00000000:2694 00000000:0000 0A 00000000:00000000\n"  # 0.0.0.0:9876 LISTEN
        + "   2: 0100007F:2382 0100007F:A000 01 00000000:00000000\n"  # established: not listed
    )
    (tmp_path / "tcp6").write_text(
        header + "   0: 00000000000000000000000000000000:2382 00000000:0000 0A 0:0\n"
    )
    assert listening_addresses(9090, tmp_path) == ["127.0.0.1", "::"]
    assert listening_addresses(9876, tmp_path) == ["0.0.0.0"]
    assert listening_addresses(1234, tmp_path) == []


def test_web_viewer_is_localhost_only_by_default_and_opens_on_request():
    port = _free_port()
    server = WebViewerServer(GRPC_URL, port)
    try:
        assert listening_addresses(port) == ["127.0.0.1"]
        assert server.bound == [f"127.0.0.1:{port}"]
        assert server.url == f"http://127.0.0.1:{port}/?url={GRPC_URL}"
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as page:
            assert b"web viewer" in page.read().lower()
    finally:
        server.stop()
    assert listening_addresses(port) == []
    opened = WebViewerServer(GRPC_URL, port, "0.0.0.0")
    try:
        assert listening_addresses(port) == ["0.0.0.0"]
    finally:
        opened.stop()


def test_a_bind_address_not_of_this_machine_is_refused_then_a_good_one_works():
    port = _free_port()
    with pytest.raises(ValueError, match="did not start listening on 192.0.2.1"):
        WebViewerServer(GRPC_URL, port, "192.0.2.1")  # TEST-NET-1: never local
    server = WebViewerServer(GRPC_URL, port, "127.0.0.1")
    try:
        assert listening_addresses(port) == ["127.0.0.1"]
    finally:
        server.stop()
