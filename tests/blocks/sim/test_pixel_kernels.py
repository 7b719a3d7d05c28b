"""The compiled pixel firing (blocks/sim/pixel_kernels.py) gives the events of the array code
it replaced (tests/blocks/sim/pixel_reference.py), in the same order: the same pixels,
polarities and reference levels, and times within 1e-6 us, on windows made to exercise every
branch (ramps, constant inputs with their exponential responses, jumps of many thresholds
at once with the refractory period between). The float times differ in the last bits
(numpy's vectorised log, and its grouped running maximum by offsets, round differently);
the camera's events, whole microseconds, are the same: a simulated run gives identical
event packets either way."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from ultrafine.blocks.sim.pixels import PixelArray, PixelParams

sys.path.insert(0, str(Path(__file__).parent))
from pixel_reference import reference_events  # noqa: E402

W, H = 40, 20
ROOT = Path(__file__).resolve().parents[3]


def windows(seed: int, n: int = 30):
    """(idx, times_us, intensity) windows on the same pixels, light changing every way."""
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(W * H, size=300, replace=False))
    level = np.exp(rng.uniform(np.log(1e3), np.log(1e7), idx.size))  # e-/s: dim to bright
    t = 0
    for _ in range(n):
        steps = int(rng.integers(5, 60))
        times = t + np.cumsum(np.r_[0, rng.integers(20, 400, steps)])
        light = np.empty((steps + 1, idx.size))
        light[0] = level
        for k in range(1, steps + 1):
            change = np.exp(rng.normal(0, 0.15, idx.size))
            jump = rng.random(idx.size) < 0.03  # several thresholds at once
            size = int(jump.sum())
            change[jump] *= np.exp(rng.choice([-1, 1], size) * rng.uniform(0.5, 3.0, size))
            flat = rng.random(idx.size) < 0.2  # a constant input: the response is exponential
            change[flat] = 1.0
            light[k] = np.clip(light[k - 1] * change, 10.0, 1e9)
        level, t = light[-1], int(times[-1])
        yield idx, times, light


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_kernel_fires_the_events_of_the_array_code(seed):
    params = PixelParams(refractory_us=150.0, tau_max_us=20_000.0)
    compiled = PixelArray(W, H, params, np.random.default_rng(seed))
    reference = PixelArray(W, H, params, np.random.default_rng(seed))
    reference._events = lambda *a: reference_events(reference, *a)  # noqa: SLF001
    total, multi = 0, 0
    for idx, times, light in windows(seed):
        got = compiled.advance(idx, times, light)
        want = reference.advance(idx, times, light)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert got[2].dtype == want[2].dtype and np.allclose(got[2], want[2], rtol=0, atol=1e-6)
        total += got[0].size
        pix, counts = np.unique(got[0], return_counts=True)
        multi += int((counts > 1).sum())
    assert np.array_equal(compiled.l_ref, reference.l_ref)
    assert np.allclose(compiled.t_last, reference.t_last, rtol=0, atol=1e-6)
    assert total > 2000 and multi > 100  # events, and pixels that fired several in a window


def _packets(tmp_path, name: str) -> np.ndarray:
    from ultrafine.runtime.execution.runner import run_graph
    from ultrafine.runtime.loading.loader import load_graph
    from ultrafine.runtime.recording.read import read_messages
    from ultrafine.runtime.wire import decode

    graph = load_graph(ROOT / "graphs" / "sim-events.yaml",
                       {"trajectory": "square", "noise": 1e-7, "duration_s": 2.0},
                       extra_record=["camera.events"])  # fmt: skip
    assert run_graph(graph, tmp_path / name, quiet=True).exit_code == 0
    return np.concatenate([decode(m.data).events
                           for m in read_messages(tmp_path / name / "recording.mcap")])  # fmt: skip


def test_a_simulated_run_gives_the_same_event_packets(tmp_path, monkeypatch):
    compiled = _packets(tmp_path, "compiled")
    monkeypatch.setattr(PixelArray, "_events", lambda self, *a: reference_events(self, *a))
    reference = _packets(tmp_path, "reference")
    assert compiled.size > 100_000 and np.array_equal(compiled, reference)
