"""The sensor's geometry is defined once (blocks/sensor.py): every block parameter and
message field for it defaults to SENSOR, and no other module of blocks/ writes the numbers."""

from __future__ import annotations

import dataclasses
import io
import tokenize
from pathlib import Path

from ultrafine.blocks.messages.events import EventPacket
from ultrafine.blocks.messages.perception import EventBatch, EventFrame
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.registry import builtin_blocks

BLOCKS = Path(__file__).resolve().parents[2] / "blocks"
GEOMETRY = {f.name: getattr(SENSOR, f.name) for f in dataclasses.fields(SENSOR)}


def test_every_geometry_param_defaults_to_the_sensor():
    seen = 0
    for name, cls in builtin_blocks().items():
        for param, spec in cls.PARAMS.items():
            if param in GEOMETRY:
                assert spec.default == GEOMETRY[param], f"{name}.{param}"
                seen += 1
    assert seen >= 8  # camera (4), trackers, stage-aware filter and controllers, writer


def test_the_messages_sensor_size_is_the_sensors():
    for cls in (EventPacket, EventBatch, EventFrame):
        msg = cls()
        assert (msg.width, msg.height) == (SENSOR.width_px, SENSOR.height_px)


def test_no_other_module_writes_the_geometry_numbers():
    numbers = {repr(v) for v in GEOMETRY.values()}  # "1280", "720", "4.86", "237.6"
    found = []
    for path in BLOCKS.rglob("*.py"):
        if path.name == "sensor.py":
            continue
        tokens = tokenize.generate_tokens(io.StringIO(path.read_text()).readline)
        found += [f"{path.relative_to(BLOCKS)}:{t.start[0]}" for t in tokens
                  if t.type == tokenize.NUMBER and t.string in numbers]  # fmt: skip
    assert not found, found
