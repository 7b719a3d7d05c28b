"""Two network namespaces joined by a veth pair: two "hosts" on one Linux machine.

Used by ``ultrafine bench link`` and the tests of distributed graphs (root needed). The
namespaces get 10.77.0.1/24 and 10.77.0.2/24 and their loopback; nothing is routed out
of them, so traffic stays between the two.
"""

from __future__ import annotations

import itertools
import os
import subprocess

ADDRESSES = ("10.77.0.1", "10.77.0.2")
_count = itertools.count()


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=10)


class VethPair:
    """Namespaces ``<tag>a``/``<tag>b`` with devices ``<tag>va``/``<tag>vb``; ``close`` removes
    them. Raises OSError or CalledProcessError where they cannot be made."""

    def __init__(self, tag: str | None = None) -> None:
        tag = tag or f"uf{os.getpid() % 100000}x{next(_count)}"
        self.ns = (f"{tag}a", f"{tag}b")
        self.dev = (f"{tag}va", f"{tag}vb")
        self.ip = ADDRESSES
        try:
            for ns in self.ns:
                _ip("netns", "add", ns)
            _ip("link", "add", self.dev[0], "type", "veth", "peer", "name", self.dev[1])
            for ns, dev, addr in zip(self.ns, self.dev, ADDRESSES, strict=True):
                _ip("link", "set", dev, "netns", ns)
                _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
                _ip("-n", ns, "link", "set", dev, "up")
                _ip("-n", ns, "link", "set", "lo", "up")
        except (OSError, subprocess.SubprocessError):
            self.close()
            raise

    def exec_prefix(self, side: int) -> list[str]:
        """The command prefix that runs a program in namespace 0 or 1."""
        return ["ip", "netns", "exec", self.ns[side]]

    def link(self, up: bool) -> None:
        """Take both ends of the veth link down, or bring them back."""
        for ns, dev in zip(self.ns, self.dev, strict=True):
            _ip("-n", ns, "link", "set", dev, "up" if up else "down")

    def close(self) -> None:
        for ns in self.ns:
            _ip("netns", "del", ns, check=False)
        _ip("link", "del", self.dev[0], check=False)
