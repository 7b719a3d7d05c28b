"""``ultrafine bench decode``: EVT 3.0 decoding speed, M events/s on one core.

Two inputs: the recorded Gen4.1 fixture's data repeated to a meaningful size (real sensor
word mix), and a large synthetic stream written by ``Evt3Writer``. Each is decoded from a file
in the page cache by ``open_events`` (1 MiB chunks, bounded memory) with each of ultrafine's
EVT3 backends (``numba`` where numba is installed, and ``numpy``) and, side by side on the same
file, by expelliarmus and evlib where they are installed ("not installed" otherwise; they are
not project dependencies). The decoders take turns within each round, so a busy machine slows
them alike; the rate shown is the median over the rounds (five; one with ``--quick``).
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles import evt3
from ultrafine.drivers.eventfiles.evt3_writer import Evt3Writer, evt3_header
from ultrafine.drivers.eventfiles.raw_header import read_raw_header
from ultrafine.drivers.eventfiles.reader import open_events
from ultrafine.tools.benchkit import Targets, run_bench, verdict_for

FIXTURE = Path(__file__).resolve().parents[1].parent / "shared" / "fixtures" / "events"
REAL = FIXTURE / "evt3_gen41_sample.raw"
TARGETS: Targets = {
    "ultrafine-numba_real_mev_s": ("ultrafine EVT3 numba, recorded data", "Mev/s", 50.0, "min"),
    "ultrafine-numba_synthetic_mev_s": ("ultrafine EVT3 numba, synthetic", "Mev/s", 50.0, "min"),
    "ultrafine-numpy_real_mev_s": ("ultrafine EVT3 numpy, recorded data", "Mev/s", None, "min"),
    "ultrafine-numpy_synthetic_mev_s": ("ultrafine EVT3 numpy, synthetic", "Mev/s", None, "min"),
}
OTHERS = ("expelliarmus", "evlib")


def synthetic_events(n: int, seed: int = 0) -> np.ndarray:
    """A star-field-like stream: ~1 event per 2 us, bursts along rows (vector material)."""
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, dtype=EVENT_DTYPE)
    ev["t"] = np.cumsum(rng.poisson(0.5, n))
    ev["y"] = rng.integers(0, 720, n)
    ev["x"] = rng.integers(0, 1280, n)
    ev["p"] = rng.integers(0, 2, n)
    # Bursts of 8 events at one time and row, x rising by 1..2 px.
    runs = n // 16
    starts = np.sort(rng.choice(n // 8, runs, replace=False)) * 8
    idx = starts[:, None] + np.arange(8)
    ev["t"][idx] = ev["t"][starts][:, None]
    ev["y"][idx] = ev["y"][starts][:, None]
    ev["p"][idx] = ev["p"][starts][:, None]
    x0 = np.minimum(ev["x"][starts], 1280 - 17)[:, None]
    ev["x"][idx] = x0 + np.cumsum(rng.integers(1, 3, (runs, 8)), axis=1) - 1
    ev["t"] = np.maximum.accumulate(ev["t"])
    return ev


def repeated_fixture(path: Path, min_bytes: int) -> Path:
    """The fixture's header once, then its data repeated to at least ``min_bytes``."""
    data = REAL.read_bytes()
    with open(REAL, "rb") as f:
        body = data[read_raw_header(f, REAL).size :]
    reps = max(1, -(-min_bytes // len(body)))
    path.write_bytes(evt3_header(1280, 720) + body * reps)
    return path


def _ultrafine(backend: str) -> Callable[[Path], int]:
    """Decode with ``open_events`` as a user would, the EVT3 backend chosen as users can."""

    def run(path: Path) -> int:
        old = os.environ.get("ULTRAFINE_NO_NUMBA")
        os.environ["ULTRAFINE_NO_NUMBA"] = "1" if backend == "numpy" else "0"
        try:
            with open_events(path) as r:
                if r._decoder.backend != backend:
                    raise RuntimeError(f"asked for the {backend} backend, got another")
                return sum(len(c) for c in r)
        finally:
            if old is None:
                del os.environ["ULTRAFINE_NO_NUMBA"]
            else:
                os.environ["ULTRAFINE_NO_NUMBA"] = old

    return run


def _expelliarmus(path: Path) -> int:
    from expelliarmus import Wizard

    return len(Wizard(encoding="evt3", fpath=str(path)).read())


def _evlib(path: Path) -> int:
    import evlib

    ev = evlib.load_events(str(path))
    return len(ev.collect() if hasattr(ev, "collect") else ev)


def median_rates(decoders: dict, path: Path, rounds: int) -> tuple[dict, dict[str, str]]:
    """({decoder: (M events/s of each round, events)}, {decoder: error}), taking turns."""
    runs: dict[str, tuple[list[float], int]] = {}
    failed: dict[str, str] = {}
    for name, fn in decoders.items():  # a warm-up (JIT and caches); failures show here
        try:
            runs[name] = ([], fn(path))
        except Exception as exc:  # another library failing is a result, not a crash
            failed[name] = repr(exc)[:200]
    for _ in range(rounds):
        for name, (rates, _n) in runs.items():
            t0 = time.perf_counter()
            n = decoders[name](path)
            rates.append(n / (time.perf_counter() - t0) / 1e6)
    return runs, failed


def measure(quick: bool) -> tuple[dict[str, float], dict]:
    """Rates by TARGETS name and for the other decoders; details: sizes, counts, missing."""
    if not REAL.exists():
        raise RuntimeError(f"the fixture {REAL} is not present")
    size = (4 if quick else 64) << 20
    n_syn = 500_000 if quick else 20_000_000
    rounds = 1 if quick else 5
    values: dict[str, float] = {}
    details: dict = {"not_installed": [], "events": {}, "file_bytes": {}, "rounds_mev_s": {}}
    with tempfile.TemporaryDirectory(prefix="ultrafine-bench-decode-") as tmp:
        files = {"real": repeated_fixture(Path(tmp) / "real.raw", size)}
        files["synthetic"] = Path(tmp) / "synthetic.raw"
        with Evt3Writer(files["synthetic"], 1280, 720) as w:
            for part in np.array_split(synthetic_events(n_syn), max(1, n_syn // 2_000_000)):
                w.write(part)
        decoders = {f"ultrafine-{b}": _ultrafine(b) for b in evt3.BACKENDS}
        decoders.update(expelliarmus=_expelliarmus, evlib=_evlib)
        if evt3.numba_backend() is None:
            details["not_installed"].append("ultrafine-numba")
            decoders.pop("ultrafine-numba")
        for name in OTHERS:
            if importlib.util.find_spec(name) is None:
                details["not_installed"].append(name)
                decoders.pop(name)
        for kind, path in files.items():
            details["file_bytes"][kind] = path.stat().st_size
            runs, failed = median_rates(decoders, path, rounds)
            for name, err in failed.items():
                details.setdefault("failed", {})[f"{name}_{kind}"] = err
            for name, (rates, n) in runs.items():
                values[f"{name}_{kind}_mev_s"] = float(np.median(rates))
                details["events"][f"{name}_{kind}"] = n
                details["rounds_mev_s"][f"{name}_{kind}"] = rates
    return values, details


verdict = verdict_for(TARGETS)


def report(values: dict[str, float], details: dict, host: dict, vers: dict) -> str:
    """The printed table: each decoder's rate on each input, targets for ultrafine's."""
    lines = [
        "median M events/s over the rounds (decoders taking turns; compare within one run)",
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']})",
        f"python {vers['python']}, numpy {vers.get('numpy', '?')}",
        "inputs: " + ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in details["file_bytes"].items()),
        "",
        f"{'decoder':<17}{'input':<11}{'Mev/s':>8}{'events':>13}  target",
    ]
    for key, rate in values.items():
        name, kind = key.removesuffix("_mev_s").split("_", 1)
        goal = ""
        if key in TARGETS and TARGETS[key][2] is not None:
            goal = f">= {TARGETS[key][2]:g}  {verdict(key, rate)}"
        n = details["events"][f"{name}_{kind}"]
        lines.append(f"{name:<17}{kind:<11}{rate:>8.1f}{n:>13,}  {goal}".rstrip())
    for name in details["not_installed"]:
        lines.append(f"{name:<17}not installed")
    for key, err in details.get("failed", {}).items():
        lines.append(f"{key:<25}failed: {err}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine bench decode [--quick] [--json PATH]``."""
    return run_bench(
        argv,
        name="decode",
        doc=__doc__,
        quick_help="small inputs, one run (for tests)",
        measure=measure,
        report=report,
        targets=TARGETS,
        details_key="details",
    )
