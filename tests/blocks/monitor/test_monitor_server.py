"""The monitor's HTTP server: stalled clients never hold up publishing; where it listens."""

from __future__ import annotations

import json
import socket
import time
import urllib.error
import urllib.request

import pytest

from ultrafine.blocks.monitor.live_source import LiveSource
from ultrafine.runtime.monitor_server import MonitorServer, MonitorServerError


def get(url: str, timeout: float = 5.0) -> bytes:
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return r.read()


@pytest.fixture
def served():
    source = LiveSource()
    server = MonitorServer(source, b"<html>page</html>", port=0, client_timeout_s=1.0)
    server.start()
    yield source, server
    server.close()


def test_page_snapshot_and_errors(served):
    source, server = served
    assert get(server.url) == b"<html>page</html>"
    assert json.loads(get(server.url + "snapshot.json"))["waiting"] is True
    source.publish({"seq": 7, "mode": "live"}, ())
    assert json.loads(get(server.url + "snapshot.json")) == {"seq": 7, "mode": "live"}
    with pytest.raises(urllib.error.HTTPError) as e:
        get(server.url + "frame.png")  # no frame yet
    assert e.value.code == 404
    with pytest.raises(urllib.error.HTTPError) as e:
        get(server.url + "nothing")
    assert e.value.code == 404


def test_a_client_that_never_reads_does_not_block_publishing_or_other_clients(served):
    source, server = served
    source.publish({"seq": 1, "pad": "x" * 8_000_000}, ())  # more than socket buffers hold
    stalled = socket.socket()
    stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stalled.connect(("127.0.0.1", server.port))
    stalled.sendall(b"GET /snapshot.json HTTP/1.1\r\nHost: x\r\n\r\n")  # and never reads
    silent = socket.socket()  # connects and never even asks
    silent.connect(("127.0.0.1", server.port))
    time.sleep(0.3)  # the server's thread is now stuck writing to the stalled client
    t0 = time.perf_counter()
    for k in range(2, 10_002):
        source.publish({"seq": k, "mode": "live"}, ())
    publish_s = time.perf_counter() - t0
    assert publish_s < 0.5, f"10000 publications took {publish_s:.3f} s"
    t0 = time.perf_counter()
    assert json.loads(get(server.url + "snapshot.json"))["seq"] == 10_001
    assert time.perf_counter() - t0 < 1.0  # another client is served at once
    stalled.close()
    silent.close()


def test_default_address_is_loopback_and_the_address_is_honoured():
    server = MonitorServer(LiveSource(), b"p", port=0)
    assert server.address == "127.0.0.1"
    server.start()
    try:
        assert server.url.startswith("http://127.0.0.1:")
        assert server._httpd.server_address[0] == "127.0.0.1"
    finally:
        server.close()
    other = MonitorServer(LiveSource(), b"p", address="127.0.0.2", port=0)
    other.start()
    try:
        assert get(f"http://127.0.0.2:{other.port}/") == b"p"
        with pytest.raises(OSError):  # not listening on 127.0.0.1
            socket.create_connection(("127.0.0.1", other.port), timeout=1).close()
    finally:
        other.close()


def test_a_port_in_use_is_a_clear_error(served):
    _, server = served
    again = MonitorServer(LiveSource(), b"p", port=server.port)
    with pytest.raises(
        MonitorServerError, match=r"cannot listen on 127.0.0.1:\d+: address already in use"
    ):
        again.start()
