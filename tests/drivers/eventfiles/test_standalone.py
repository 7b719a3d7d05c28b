"""The event-file formats are a plain library: reading and writing a file with them loads
neither the framework nor the blocks (drivers/ imports nothing of ours)."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import sys, numpy as np
from ultrafine.drivers.eventfiles import open_events
from ultrafine.drivers.eventfiles.writers import open_writer
from ultrafine.drivers.event_records import EVENT_DTYPE
events = np.zeros(1000, EVENT_DTYPE)
events["x"], events["y"] = np.arange(1000) % 640, np.arange(1000) % 480
events["t"], events["p"] = np.arange(1000) * 10, np.arange(1000) % 2
path = sys.argv[1]
with open_writer(path, 640, 480) as w:
    w.write(events)
got = np.concatenate(list(open_events(path)))
assert (got == events).all(), "round trip"
ours = sorted(m for m in sys.modules if m.startswith("ultrafine.") and
              not m.startswith("ultrafine.drivers"))
print("loaded:", ours)
"""


def test_reading_and_writing_events_needs_no_framework(tmp_path):
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "e.raw")],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "loaded: []" in done.stdout
