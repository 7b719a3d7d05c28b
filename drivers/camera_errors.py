"""The errors event camera drivers raise: one message a user can act on, no SDK traceback."""

from __future__ import annotations


class CameraError(OSError):
    """A camera that cannot be opened, configured or read (an I/O error: a run that meets
    one prints its message, without a traceback)."""


class CameraSdkMissing(CameraError):
    """The vendor SDK a driver needs is not installed; the message says what to install."""


class CameraSettingsError(ValueError):
    """A bad camera settings or bias file: ``path``, ``line`` (1-based, None if unknown)."""

    def __init__(self, path, line: int | None, message: str) -> None:
        self.path, self.line, self.reason = str(path), line, message
        where = f":{line}" if line is not None else ""
        super().__init__(f"{self.path}{where}: {message}")
