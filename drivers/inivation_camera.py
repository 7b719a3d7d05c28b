"""iniVation cameras (DVXplorer, DAVIS) through dv-processing (the ``inivation`` extra).

The SDK is imported when a camera is opened, not with this module. ``recording=`` opens an
AEDAT 4 file through dv-processing's own ``MonoCameraRecording`` instead of a camera: the
same reading code path, usable without hardware.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ultrafine.drivers.event_records import EVENT_DTYPE

from .camera_errors import CameraError, CameraSdkMissing
from .camera_settings import CameraSettings

INSTALL = "pip install 'ultrafine[inivation]'"
# settings key -> (dv-processing setter, how to convert the value)
SETTERS = {
    "contrast_threshold_on": ("setContrastThresholdOn", int),
    "contrast_threshold_off": ("setContrastThresholdOff", int),
    "flip_horizontal": ("setFlipHorizontal", bool),
    "flip_vertical": ("setFlipVertical", bool),
    "crop_px": ("setCropArea", tuple),
}


def import_dv():
    try:
        import dv_processing
    except ImportError:
        raise CameraSdkMissing(
            f"iniVation cameras need dv-processing, which is not installed: {INSTALL}"
        ) from None
    return dv_processing


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


class InivationCamera:
    """A dv-processing event source: ``read()`` gives the next EVENT_DTYPE batch or None."""

    name = "inivation"

    def __init__(
        self, serial: str = "", recording=None, settings: CameraSettings | None = None
    ) -> None:
        dv = import_dv()
        settings = settings or CameraSettings()
        serial = serial or settings.serial
        self.live = recording is None
        self._source = (
            self._open_camera(dv, serial) if self.live else self._open_file(dv, recording)
        )
        self.apply(settings, dv)
        size = self._source.getEventResolution()
        if size is None:
            raise CameraError(f"{self.describe}: it has no event stream")
        self.width, self.height = int(size[0]), int(size[1])

    def _open_camera(self, dv, serial: str):
        self.describe = f"iniVation camera {serial!r}" if serial else "iniVation camera"
        try:
            if hasattr(dv.io, "camera") and hasattr(dv.io.camera, "open"):  # dv-processing 2.x
                if not dv.io.camera.discover():
                    raise CameraError("no iniVation camera is connected (dv-processing found none)")
                return dv.io.camera.open(serial) if serial else dv.io.camera.open()
            return dv.io.CameraCapture(serial) if serial else dv.io.CameraCapture()  # 1.x
        except CameraError:
            raise
        except Exception as exc:  # the SDK raises RuntimeError with a C++ trace below
            raise CameraError(f"cannot open the {self.describe}: {_first_line(exc)}") from None

    def _open_file(self, dv, recording):
        path = Path(recording)
        self.describe = f"recording {path}"
        if not path.is_file():
            raise CameraError(f"{self.describe}: no such file")
        try:
            return dv.io.MonoCameraRecording(str(path))
        except Exception as exc:
            raise CameraError(
                f"dv-processing cannot open {self.describe}: {_first_line(exc)}"
            ) from None

    def apply(self, settings: CameraSettings, dv=None) -> None:
        """Apply the ``inivation`` section; a setting this source lacks is an error."""
        for key, value in settings.inivation.items():
            if key == "batch_interval_ms":
                setter, arg = "setTimeInterval", _timedelta(value)
            else:
                setter, convert = SETTERS[key]
                arg = convert(value)
            fn = getattr(self._source, setter, None)
            if fn is None:
                raise CameraError(f"{self.describe} has no setting {key} ({setter})")
            try:
                fn(arg)
            except Exception as exc:
                raise CameraError(f"{self.describe}: {key}={value!r}: {_first_line(exc)}") from None

    @property
    def running(self) -> bool:
        return bool(self._source.isRunning())

    def read(self) -> np.ndarray | None:
        """The next batch of events (times in us, the source's clock), or None if none yet."""
        try:
            batch = self._source.getNextEventBatch()
        except Exception as exc:
            raise CameraError(
                f"{self.describe}: reading events failed: {_first_line(exc)}"
            ) from None
        if batch is None:
            return None
        raw = batch.numpy()
        out = np.empty(len(raw), EVENT_DTYPE)
        out["x"], out["y"], out["t"] = raw["x"], raw["y"], raw["timestamp"]
        out["p"] = raw["polarity"] != 0
        return out

    def close(self) -> None:
        self._source = _Closed()


def _timedelta(ms: float):
    import datetime

    return datetime.timedelta(milliseconds=ms)


class _Closed:
    """What a closed camera reads as: nothing, not running (dv closes on release)."""

    def isRunning(self) -> bool:  # noqa: N802 - dv-processing's name
        return False

    def getNextEventBatch(self):  # noqa: N802
        return None
