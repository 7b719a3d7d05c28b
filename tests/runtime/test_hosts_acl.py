"""Mutual TLS and access control from graphs/zenoh/ templates, with real certificates.

A CA and certificates are made with openssl; the Jetson's gateway session runs the
jetson.json5 template. Over TLS, the controller (CN jetson-controller) may publish stage
commands, the desktop (a valid certificate, CN desktop) may connect but its commands
are dropped by the access control, and neither plain TCP nor a certificate from another
CA gets a session at all.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest

from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.runtime.transport import ZenohTransport
from ultrafine.runtime.wire import decode, encode

TEMPLATES = Path(__file__).resolve().parents[2] / "graphs" / "zenoh"
KEY = "ultrafine/desktop-jetson/pid/command"  # the stage's command input


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def _cert(d: Path, ca: str, name: str) -> None:
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{name}.key", "-out",
             f"{name}.csr", "-subj", f"/CN={name}", cwd=d)  # fmt: skip
    (d / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key",
             "-CAcreateserial", "-out", f"{name}.pem", "-days", "2", "-extfile", "ext.cnf",
             cwd=d)  # fmt: skip


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed: certificates cannot be made")
    d = tmp_path_factory.mktemp("certs")
    for ca in ("ca", "other-ca"):
        _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{ca}.key",
                 "-out", f"{ca}.pem", "-days", "2", "-subj", f"/CN={ca}", cwd=d)  # fmt: skip
    for name in ("jetson-gateway", "jetson-controller", "desktop"):
        _cert(d, "ca", name)
    _cert(d, "other-ca", "intruder")
    return d


def _config(certs: Path, template: str, client: str = "", ca: str = "ca") -> str:
    text = (TEMPLATES / template).read_text().replace("/etc/ultrafine/certs", str(certs))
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
            put = transport.publisher(KEY, lossless=False)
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
            ("a certificate from another CA", _config(certs, "client.json5", "intruder", "ca")),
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
