"""Prophesee cameras through OpenEB / Metavision's Python bindings (``metavision_hal``,
``metavision_core``), imported when a camera is opened, not with this module.

The camera is opened with ``DeviceDiscovery.open``, its biases set through ``I_LL_Biases``
(and the event rate controller through ``I_ERC``), and its CD events read by a background
thread from ``EventsIterator.from_device`` into a bounded queue that ``read()`` drains
without blocking. ``recording=`` opens a RAW/HDF5/DAT file through the same iterator.
"""

from __future__ import annotations

import queue
import threading
import time
from pathlib import Path

import numpy as np

from ultrafine.drivers.event_records import EVENT_DTYPE

from .camera_errors import CameraError, CameraSdkMissing
from .camera_settings import CameraSettings

INSTALL = (
    "install OpenEB (github.com/prophesee-ai/openeb, built with its Python bindings) or the "
    "Metavision SDK, and put its Python folder on PYTHONPATH; OpenEB is not on PyPI"
)
QUEUE_BATCHES = 1000  # 1 s of 1 ms batches: beyond that a live camera's events are dropped


def import_metavision():
    try:
        from metavision_core.event_io import EventsIterator
        from metavision_hal import DeviceDiscovery
    except ImportError as exc:
        raise CameraSdkMissing(
            f"Prophesee cameras need Metavision's Python bindings ({exc.name or exc} is "
            f"missing): {INSTALL}"
        ) from None
    return DeviceDiscovery, EventsIterator


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


class PropheseeCamera:
    """A Metavision event source: ``read()`` gives the next EVENT_DTYPE batch or None."""

    name = "prophesee"

    def __init__(
        self,
        serial: str = "",
        recording=None,
        settings: CameraSettings | None = None,
        batch_us: int = 1000,
    ) -> None:
        discovery, events_iterator = import_metavision()
        settings = settings or CameraSettings()
        serial = serial or settings.serial
        self.live = recording is None
        if self.live:
            self.describe = f"Prophesee camera {serial!r}" if serial else "Prophesee camera"
            try:
                device = discovery.open(serial)
            except Exception as exc:
                raise CameraError(f"cannot open the {self.describe}: {_first_line(exc)}") from None
            if device is None:
                raise CameraError(f"no {self.describe} found (is it plugged in, its plugin on?)")
            self._apply(device, settings)
            self._iter = events_iterator.from_device(device=device, delta_t=batch_us)
        else:
            self.describe = f"recording {recording}"
            if not Path(recording).is_file():
                raise CameraError(f"{self.describe}: no such file")
            if settings.biases or settings.erc_rate_ev_per_s:
                raise CameraError(f"{self.describe}: biases apply to cameras, not recordings")
            self._iter = events_iterator(input_path=str(recording), delta_t=batch_us)
        self.height, self.width = (int(v) for v in self._iter.get_size())
        self._queue: queue.Queue = queue.Queue(QUEUE_BATCHES)
        self.dropped_events = 0
        self._error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, name="prophesee-camera", daemon=True)
        self._thread.start()

    def _apply(self, device, settings: CameraSettings) -> None:
        if settings.biases:
            biases = device.get_i_ll_biases()
            if biases is None:
                raise CameraError(f"the {self.describe} does not expose its biases")
            for name, value in settings.biases.items():
                if not biases.set(name, int(value)):
                    raise CameraError(f"the {self.describe} refused bias {name}={value}")
        if settings.erc_rate_ev_per_s:
            erc = device.get_i_erc_module()
            if erc is None:
                raise CameraError(f"the {self.describe} has no event rate controller")
            erc.enable(True)
            erc.set_cd_event_rate(int(settings.erc_rate_ev_per_s))

    def _pump(self) -> None:
        try:
            for evs in self._iter:
                if self._stop.is_set():
                    return
                out = np.empty(len(evs), EVENT_DTYPE)
                out["x"], out["y"], out["t"] = evs["x"], evs["y"], evs["t"]
                out["p"] = evs["p"] > 0
                if not self.live:
                    self._queue.put(out)  # a file waits for its reader
                    continue
                try:
                    self._queue.put_nowait(out)
                except queue.Full:
                    self.dropped_events += len(out)  # never stall the camera's USB stream
        except Exception as exc:
            self._error = f"{self.describe}: reading events failed: {_first_line(exc)}"
        finally:
            self._queue.put(None)  # the end of the stream

    @property
    def running(self) -> bool:
        return self._thread.is_alive() or not self._queue.empty()

    def read(self) -> np.ndarray | None:
        try:
            batch = self._queue.get_nowait()
        except queue.Empty:
            return None
        if batch is None and self._error:
            raise CameraError(self._error)
        return batch

    def close(self) -> None:
        self._stop.set()
        deadline = time.monotonic() + 2.0  # the SDK's iterator yields every batch_us
        while self._thread.is_alive() and time.monotonic() < deadline:
            try:  # unblock a pump waiting on a full queue
                self._queue.get(timeout=0.05)
            except queue.Empty:
                pass
