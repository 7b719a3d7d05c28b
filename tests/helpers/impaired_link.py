"""A second link between the two test hosts with added delay and random loss (no netem).

This kernel has no ``tc netem`` and the machine no ``iptables``/``nft`` with a random
drop, so the impairment is done in user space, on IP packets: a relay process opens two
TUN devices, moves one into each host's namespace (``10.78.0.1`` in the first, peer
``10.78.0.2`` in the second, point to point) and copies every packet from one to the
other after ``delay_ms``, dropping each with probability ``loss``. It is the kernel's own
TCP (zenoh's link) that sees the losses and retransmits, as on a lossy wire; packets stay
in order (one FIFO per direction), the delay is per direction (so the round trip grows by
twice it). Test infrastructure, not product code (tests of issue 7).

    with ImpairedLink(ns_a, ns_b) as link:   # addresses link.ip[0], link.ip[1]
        link.set(delay_ms=20, loss=0.05)     # takes effect for packets read from now on
        link.set(0, 0)
        link.stats()                         # {"forwarded": n, "dropped": n}
"""

from __future__ import annotations

import collections
import fcntl
import json
import os
import random
import struct
import subprocess
import sys
import threading
import time

IP = ("10.78.0.1", "10.78.0.2")
TUNSETIFF, IFF_TUN, IFF_NO_PI = 0x400454CA, 0x0001, 0x1000


def _tun(name: str) -> int:
    fd = os.open("/dev/net/tun", os.O_RDWR)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TUN | IFF_NO_PI))
    return fd


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


class _Relay:
    """The relay process: two TUN devices, one thread pair per direction, control on stdin."""

    def __init__(self, ns: tuple[str, str], tag: str, seed: int) -> None:
        names = (f"{tag}ta", f"{tag}tb")
        self.fds = [_tun(n) for n in names]
        for i, (n, space) in enumerate(zip(names, ns, strict=True)):
            _ip("link", "set", n, "netns", space)
            _ip("-n", space, "addr", "add", IP[i], "peer", f"{IP[1 - i]}/32", "dev", n)
            _ip("-n", space, "link", "set", n, "up")
        self.delay_ns, self.loss = 0, 0.0
        self.rng = random.Random(seed)
        self.counts = {"forwarded": 0, "dropped": 0}
        for src, dst in ((0, 1), (1, 0)):
            queue: collections.deque = collections.deque()
            ready = threading.Condition()
            threading.Thread(target=self._read, args=(src, queue, ready), daemon=True).start()
            threading.Thread(target=self._write, args=(dst, queue, ready), daemon=True).start()

    def _read(self, src: int, queue: collections.deque, ready: threading.Condition) -> None:
        while True:
            packet = os.read(self.fds[src], 65536)
            if self.loss and self.rng.random() < self.loss:
                self.counts["dropped"] += 1
                continue
            with ready:
                queue.append((time.monotonic_ns() + self.delay_ns, packet))
                ready.notify()

    def _write(self, dst: int, queue: collections.deque, ready: threading.Condition) -> None:
        while True:
            with ready:
                while not queue:
                    ready.wait()
                due, packet = queue.popleft()
            wait = (due - time.monotonic_ns()) / 1e9
            if wait > 0:
                time.sleep(wait)
            os.write(self.fds[dst], packet)
            self.counts["forwarded"] += 1

    def serve(self) -> None:
        print("ready", flush=True)
        for line in sys.stdin:  # "DELAY_MS LOSS" or "stats"; EOF ends the relay
            if line.strip() == "stats":
                print(json.dumps(self.counts), flush=True)
                continue
            delay_ms, loss = line.split()
            self.delay_ns, self.loss = int(float(delay_ms) * 1e6), float(loss)
            print("ok", flush=True)


class ImpairedLink:
    """The relay between namespaces ``ns_a`` and ``ns_b``, run as a child process."""

    def __init__(self, ns_a: str, ns_b: str, tag: str = "uf", seed: int = 7) -> None:
        self.ip = IP
        self.proc = subprocess.Popen(
            [sys.executable, __file__, ns_a, ns_b, tag, str(seed)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        self._expect("ready")

    def _expect(self, word: str, timeout_s: float = 10.0) -> str:
        box: list[str] = []
        reader = threading.Thread(target=lambda: box.append(self.proc.stdout.readline()))
        reader.start()
        reader.join(timeout_s)
        if not box or not box[0].startswith(word):
            self.close()
            err = self.proc.stderr.read()
            raise RuntimeError(f"impaired link: no {word!r} within {timeout_s} s: {box} {err}")
        return box[0]

    def set(self, delay_ms: float, loss: float) -> None:
        """Delay every packet by ``delay_ms`` (each way) and drop a fraction ``loss``."""
        self.proc.stdin.write(f"{delay_ms} {loss}\n")
        self.proc.stdin.flush()
        self._expect("ok")

    def stats(self) -> dict:
        self.proc.stdin.write("stats\n")
        self.proc.stdin.flush()
        return json.loads(self._expect("{"))

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)

    def __enter__(self) -> ImpairedLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


if __name__ == "__main__":
    _Relay((sys.argv[1], sys.argv[2]), sys.argv[3], int(sys.argv[4])).serve()
