"""Mutual TLS and access control from graphs/zenoh/ templates, with real certificates.

A CA and certificates are made with openssl; the Jetson's gateway session runs the
jetson.json5 template. Over TLS, the controller (CN jetson-controller) may publish stage
commands, the desktop (a valid certificate, CN desktop) may connect but its commands
are dropped by the access control, and neither plain TCP nor a certificate from another
CA gets a session at all.
"""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import pytest
from certs import have_openssl, make_certs

from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.runtime.transport import ZenohTransport
from ultrafine.runtime.wire import decode, encode

TEMPLATES = Path(__file__).resolve().parents[3] / "graphs" / "zenoh"
KEY = "ultrafine/desktop-jetson/pid/command"  # the stage's command input


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    if not have_openssl():
        pytest.skip("openssl is not installed: certificates cannot be made")
    return make_certs(tmp_path_factory.mktemp("certs"))


def _config(certs: Path, template: str, client: str = "", ca: str = "ca") -> str:
    text = (TEMPLATES / template).read_text().replace("/etc/ultrafine/certs", str(certs))
    # every session here is on loopback, which the template trusts (the Jetson's own
    # processes): point that subject at no interface so the certificates' names decide
    text = text.replace('interfaces: ["lo"]', 'interfaces: ["uf-none"]')
    text = text.replace("CLIENT", client).replace(f"{certs}/ca.pem", f"{certs}/{ca}.pem")
    path = certs / f"{template}-{client or 'gw'}-{ca}.json5"
    path.write_text(text)
    return str(path)


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_only_the_controller_drives_the_stage_and_strangers_get_no_session(certs):
    endpoint = f"tls/127.0.0.1:{_port()}"
    gateway = ZenohTransport([endpoint], [], config_file=_config(certs, "jetson.json5"))
    got: list[StageCommand] = []
    lock = threading.Lock()

    def take(payload: bytes) -> None:
        with lock:
            got.append(decode(payload))

    gateway.subscribe(KEY, take)
    clients = {}
    try:
        for name in ("jetson-controller", "desktop"):
            cfg = _config(certs, "client.json5", name)
            clients[name] = ZenohTransport([], [endpoint], config_file=cfg)
        for name, transport in clients.items():
            put = transport.publisher(KEY, lossless=True)  # 20 quick puts: none dropped
            assert not transport.wait_matched(5.0), f"{name} sees no subscriber: not connected"
            x = 1.0 if name == "jetson-controller" else 999.0
            for seq in range(20):
                put(encode(StageCommand(t_us=seq, x_um=x, y_um=0.0, seq=seq)))
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and len(got) < 20:
            time.sleep(0.05)
        time.sleep(0.5)  # and nothing else comes
        with lock:
            targets = sorted({c.x_um for c in got})
        assert targets == [1.0], f"stage targets received: {targets}"
        assert len(got) == 20
        for what, cfg in (
            ("plain tcp", None),
            ("a certificate from another CA", _config(certs, "client.json5", "foreigner", "ca")),
        ):
            with pytest.raises(Exception):  # noqa: B017 - zenoh raises ZError: no session
                stranger = (
                    ZenohTransport([], [endpoint.replace("tls/", "tcp/")], mode="client")
                    if cfg is None
                    else ZenohTransport([], [endpoint], config_file=cfg)
                )
                stranger.close()
                pytest.fail(f"{what} got a session")
    finally:
        for transport in clients.values():
            transport.close()
        gateway.close()
