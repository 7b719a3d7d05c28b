"""``ultrafine bench decode``: EVT 3.0 decoding speed, M events/s on one core.

Two inputs: the recorded Gen4.1 fixture's data repeated to a meaningful size (real sensor
word mix), and a large synthetic stream written by ``Evt3Writer``. Each is decoded from a file
in the page cache by ``open_events`` (1 MiB chunks, bounded memory) and, side by side on the
same file, by expelliarmus and evlib where they are installed ("not installed" otherwise; they
are not project dependencies). Best of three runs.
"""

from __future__ import annotations

import importlib.util
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ultrafine.blocks.io.evt3_writer import Evt3Writer, evt3_header
from ultrafine.blocks.io.raw_header import read_raw_header
from ultrafine.blocks.io.reader import open_events
from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.tools.benchkit import Targets, run_bench, verdict_for

FIXTURE = Path(__file__).resolve().parents[1].parent / "shared" / "fixtures" / "events"
REAL = FIXTURE / "evt3_gen41_sample.raw"
TARGETS: Targets = {
    "ultrafine_real_mev_s": ("ultrafine EVT3, recorded data", "Mev/s", 50.0, "min"),
    "ultrafine_synthetic_mev_s": ("ultrafine EVT3, synthetic", "Mev/s", 50.0, "min"),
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


def _ultrafine(path: Path) -> int:
    with open_events(path) as r:
        return sum(len(c) for c in r)


def _expelliarmus(path: Path) -> int:
    from expelliarmus import Wizard

    return len(Wizard(encoding="evt3", fpath=str(path)).read())


def _evlib(path: Path) -> int:
    import evlib

    ev = evlib.load_events(str(path))
    return len(ev.collect() if hasattr(ev, "collect") else ev)


def best_rate(fn: Callable[[Path], int], path: Path, repeats: int) -> tuple[float, int]:
    """(best M events/s over ``repeats`` runs, events decoded)."""
    best, n = float("inf"), 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        n = fn(path)
        best = min(best, time.perf_counter() - t0)
    return n / best / 1e6, n


def measure(quick: bool) -> tuple[dict[str, float], dict]:
    """Rates by TARGETS name and for the other decoders; details: sizes, counts, missing."""
    if not REAL.exists():
        raise RuntimeError(f"the fixture {REAL} is not present")
    size = (4 if quick else 64) << 20
    n_syn = 500_000 if quick else 20_000_000
    repeats = 1 if quick else 3
    values: dict[str, float] = {}
    details: dict = {"not_installed": [], "events": {}, "file_bytes": {}}
    with tempfile.TemporaryDirectory(prefix="ultrafine-bench-decode-") as tmp:
        files = {"real": repeated_fixture(Path(tmp) / "real.raw", size)}
        files["synthetic"] = Path(tmp) / "synthetic.raw"
        with Evt3Writer(files["synthetic"], 1280, 720) as w:
            for part in np.array_split(synthetic_events(n_syn), max(1, n_syn // 2_000_000)):
                w.write(part)
        decoders = {"ultrafine": _ultrafine, "expelliarmus": _expelliarmus, "evlib": _evlib}
        for name in OTHERS:
            if importlib.util.find_spec(name) is None:
                details["not_installed"].append(name)
                decoders.pop(name)
        for kind, path in files.items():
            details["file_bytes"][kind] = path.stat().st_size
            for name, fn in decoders.items():
                try:
                    rate, n = best_rate(fn, path, repeats)
                except Exception as exc:  # another library failing is a result, not a crash
                    details.setdefault("failed", {})[f"{name}_{kind}"] = repr(exc)[:200]
                    continue
                values[f"{name}_{kind}_mev_s"] = rate
                details["events"][f"{name}_{kind}"] = n
    return values, details


verdict = verdict_for(TARGETS)


def report(values: dict[str, float], details: dict, host: dict, vers: dict) -> str:
    """The printed table: each decoder's rate on each input, targets for ultrafine's."""
    lines = [
        f"machine: {host['cpu']}, {host['cpus']} cores ({host['platform']})",
        f"python {vers['python']}, numpy {vers.get('numpy', '?')}",
        "inputs: " + ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in details["file_bytes"].items()),
        "",
        f"{'decoder':<14}{'input':<11}{'Mev/s':>8}{'events':>13}  target",
    ]
    for key, rate in values.items():
        name, kind = key.removesuffix("_mev_s").split("_", 1)
        goal = ""
        if key in TARGETS:
            goal = f">= {TARGETS[key][2]:g}  {verdict(key, rate)}"
        n = details["events"][f"{name}_{kind}"]
        lines.append(f"{name:<14}{kind:<11}{rate:>8.1f}{n:>13,}  {goal}".rstrip())
    for name in details["not_installed"]:
        lines.append(f"{name:<14}not installed")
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
