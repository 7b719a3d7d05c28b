"""The HTTP side of the live view (docs/monitor.md): a page, a JSON snapshot, a frame image.

The server runs in daemon threads (``ThreadingHTTPServer``, one thread per client) and
only reads: it asks a *source* for bytes. A live source hands out the last snapshot a
block published into a :class:`Latest` (a lock-protected reference swap), so the block
never waits for a client; a client that stops reading holds only its own thread, and is
dropped after ``client_timeout_s``.

    GET /               the page (HTML)
    GET /snapshot.json  source.snapshot_json(query)   (query: the URL's parameters)
    GET /frame.png      source.frame_png(query)       (404 when there is no frame)
"""

from __future__ import annotations

import errno
import socket
import socketserver
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, Protocol
from urllib.parse import parse_qsl, urlsplit

DEFAULT_ADDRESS = "127.0.0.1"


class MonitorServerError(RuntimeError):
    """The server could not listen (address in use, no such address): a one-line reason."""


class SnapshotSource(Protocol):
    """What the server serves: bytes for a query, built in the client's thread."""

    def snapshot_json(self, query: dict[str, str]) -> bytes: ...

    def frame_png(self, query: dict[str, str]) -> bytes | None: ...


class Latest:
    """The newest value put, read by any thread: ``put`` swaps a reference under a lock
    that ``get`` holds only to read it, so a writer never waits on a reader's work."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._value: Any = None

    def put(self, value: Any) -> None:
        with self._lock:
            self._value = value

    def get(self) -> Any:
        with self._lock:
            return self._value


class _Server(ThreadingHTTPServer):
    daemon_threads = True  # a client's thread never keeps the process alive

    def server_bind(self) -> None:  # no reverse DNS lookup of the address (getfqdn)
        socketserver.TCPServer.server_bind(self)
        self.server_name, self.server_port = str(self.server_address[0]), self.server_address[1]


class _Server6(_Server):
    address_family = socket.AF_INET6


def _handler(source: SnapshotSource, page: bytes, timeout_s: float) -> type:
    class Handler(BaseHTTPRequestHandler):
        timeout = timeout_s  # a stalled client's socket times out: its thread ends
        protocol_version = "HTTP/1.1"

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            url = urlsplit(self.path)
            query = dict(parse_qsl(url.query))
            try:
                if url.path in ("/", "/index.html"):
                    self._send(200, "text/html; charset=utf-8", page)
                elif url.path == "/snapshot.json":
                    self._send(200, "application/json", source.snapshot_json(query))
                elif url.path == "/frame.png":
                    png = source.frame_png(query)
                    if png is None:
                        self._send(404, "text/plain", b"no frame yet\n")
                    else:
                        self._send(200, "image/png", png)
                else:
                    self._send(404, "text/plain", b"not found\n")
            except (BrokenPipeError, ConnectionResetError, TimeoutError):
                self.close_connection = True
            except ValueError as exc:  # a bad query (t_s=abc)
                self._send(400, "text/plain", f"{exc}\n".encode())

        def _send(self, status: int, ctype: str, body: bytes) -> None:
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
            pass  # quiet: a page polls several times a second

    return Handler


class MonitorServer:
    """Serves ``page`` and ``source`` on ``address:port`` (port 0: a free one) from daemon
    threads. ``start`` raises MonitorServerError when it cannot listen."""

    def __init__(
        self,
        source: SnapshotSource,
        page: bytes,
        *,
        address: str = DEFAULT_ADDRESS,
        port: int = 0,
        client_timeout_s: float = 5.0,
    ) -> None:
        self.source, self.page = source, page
        self.address, self.port = address, port
        self.client_timeout_s = client_timeout_s
        self._httpd: ThreadingHTTPServer | None = None

    def start(self) -> str:
        """Listen and serve in a daemon thread; return the page's URL."""
        handler = _handler(self.source, self.page, self.client_timeout_s)
        try:
            server = _Server6 if ":" in self.address else _Server
            httpd = server((self.address, self.port), handler)
        except OSError as exc:
            reason = "address already in use" if exc.errno == errno.EADDRINUSE else exc.strerror
            raise MonitorServerError(
                f"cannot listen on {self.address}:{self.port}: {reason or exc}"
            ) from None
        self._httpd = httpd
        self.port = httpd.server_address[1]
        threading.Thread(target=httpd.serve_forever, daemon=True, name="monitor-http").start()
        return self.url

    @property
    def url(self) -> str:
        host = f"[{self.address}]" if ":" in self.address else self.address
        return f"http://{host}:{self.port}/"

    def close(self) -> None:
        """Stop serving (clients being answered finish in their own threads)."""
        if self._httpd is not None:
            self._httpd.shutdown()
            self._httpd.server_close()
            self._httpd = None
