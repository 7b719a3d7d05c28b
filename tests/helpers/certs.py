"""Certificates for the mutual-TLS tests, made with openssl (tests of issue 7).

``make_certs(d)`` makes two CAs (``ca``: the mission's, ``other-ca``: a stranger's) and
certificates named by their CN: ``jetson-gateway``, ``jetson-controller``, ``desktop``,
``intruder`` signed by ``ca``, and ``foreigner`` signed by ``other-ca``. ``template``
copies a graphs/zenoh/ template with the certificate paths pointed at ``d``.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

TEMPLATES = Path(__file__).resolve().parents[2] / "graphs" / "zenoh"
SIGNED = {"ca": ("jetson-gateway", "jetson-controller", "desktop", "intruder"),
          "other-ca": ("foreigner",)}  # fmt: skip


def have_openssl() -> bool:
    return shutil.which("openssl") is not None


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def _cert(d: Path, ca: str, name: str) -> None:
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{name}.key", "-out",
             f"{name}.csr", "-subj", f"/CN={name}", cwd=d)  # fmt: skip
    (d / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key",
             "-CAcreateserial", "-out", f"{name}.pem", "-days", "2", "-extfile", "ext.cnf",
             cwd=d)  # fmt: skip


def make_certs(d: Path) -> Path:
    """Make the CAs and certificates in ``d``; return ``d``."""
    for ca, names in SIGNED.items():
        _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{ca}.key",
                 "-out", f"{ca}.pem", "-days", "2", "-subj", f"/CN={ca}", cwd=d)  # fmt: skip
        for name in names:
            _cert(d, ca, name)
    return d


def template(certs: Path, name: str, client: str = "", out: Path | None = None) -> Path:
    """graphs/zenoh/NAME with the certificates in ``certs`` (CLIENT -> ``client``), written
    to ``out`` (default: ``certs/NAME-CLIENT``); returns the path written."""
    text = (TEMPLATES / name).read_text().replace("/etc/ultrafine/certs", str(certs))
    path = out or certs / f"{client or 'gw'}-{name}"
    path.write_text(text.replace("CLIENT", client))
    return path
