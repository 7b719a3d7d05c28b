"""Every block type, constructed and stopped without being started, stops quietly.

A run whose first block fails in ``start()`` stops the graph; the others never started and
must not raise in ``stop()`` (runtime/block.py: stop runs only after start). Found by issue
15: five AttributeErrors followed one failed start.
"""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles.writers import write_events
from ultrafine.runtime import registry


def _required(name: str, tmp_path) -> dict:
    """Values for the parameters a block type cannot be built without."""
    if name == "EventFileSource":
        ev = np.zeros(10, EVENT_DTYPE)
        ev["t"] = np.arange(10) * 100
        write_events(tmp_path / "e.raw", ev, 1280, 720)
        return {"path": str(tmp_path / "e.raw")}
    if name == "RecordingSource":
        return {"path": str(tmp_path / "r.mcap"), "port": "a.b", "message_type": "Scalar"}
    return {}


BLOCK_TYPES = sorted(registry.builtin_blocks().items())


@pytest.mark.parametrize("name,cls", BLOCK_TYPES, ids=[n for n, _ in BLOCK_TYPES])
def test_a_block_that_never_started_stops_without_raising(name, cls, tmp_path):
    missing = [
        k for k, p in cls.PARAMS.items() if p.required and k not in _required(name, tmp_path)
    ]
    assert not missing, f"give {name}'s required parameters {missing} in _required()"
    block = cls(name.lower(), _required(name, tmp_path))
    block.stop()  # no start: nothing to flush or close, and no AttributeError


def test_stop_runs_after_a_start_even_one_that_failed_half_way():
    from ultrafine.runtime.block import Block

    calls = []

    class Half(Block):
        def start(self) -> None:
            calls.append("start")
            raise OSError("device gone")

        def stop(self) -> None:
            calls.append("stop")

    block = Half("half")
    block.stop()
    assert calls == []  # never started: stop does nothing
    with pytest.raises(OSError):
        block.start()
    block.stop()
    assert calls == ["start", "stop"]  # what the half start opened is closed
