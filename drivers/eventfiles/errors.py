"""The one exception event file readers raise for bad input."""

from __future__ import annotations


class EventFileError(ValueError):
    """A file that cannot be decoded: unknown format, truncated, or garbage.

    ``path`` is the file and ``offset`` the byte offset in it where the problem lies (None when
    the problem is not at one place, such as an unknown format).
    """

    def __init__(self, path, offset: int | None, message: str) -> None:
        self.path = str(path)
        self.offset = offset
        self.reason = message
        where = f" at byte {offset}" if offset is not None else ""
        super().__init__(f"{self.path}{where}: {message}")
