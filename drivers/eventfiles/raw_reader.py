"""Prophesee RAW files: the ``%`` header, then EVT 2.0, 2.1 or 3.0 words, decoded chunk by chunk."""

from __future__ import annotations

import numpy as np

from .errors import EventFileError
from .evt2 import Evt2Decoder
from .evt3 import Evt3Decoder
from .evt21 import Evt21Decoder
from .file_reader import EventFileReader
from .raw_header import RawHeader, read_raw_header

DEFAULT_CHUNK_BYTES = 1 << 20
DECODERS = {"EVT3": Evt3Decoder, "EVT2": Evt2Decoder, "EVT21": Evt21Decoder}


class RawReader(EventFileReader):
    """A RAW file's CD events; ``header`` is its parsed ``%`` header."""

    def __init__(self, path, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> None:
        if chunk_bytes < 1:
            raise ValueError("chunk_bytes must be at least 1")
        super().__init__(path)
        self.chunk_bytes = int(chunk_bytes)
        try:
            self.header: RawHeader = self._read_header()
            self.format = self.header.format
            self.width, self.height = self.header.width, self.header.height
            self._decoder = DECODERS[self.format](
                self.path, self.header.size, self.width, self.height, **self._decoder_options()
            )
        except BaseException:
            self._f.close()
            raise

    def _decoder_options(self) -> dict:
        if self.format != "EVT21":
            return {}
        return {"legacy": self.header.options.get("endianness", "").lower() == "legacy"}

    def _read_header(self) -> RawHeader:
        first = self._f.read(1)
        self._f.seek(0)
        if first != b"%":
            raise EventFileError(
                self.path, 0, "unknown format: no Prophesee RAW '%' header at the start"
            )
        head = read_raw_header(self._f, self.path)
        if head.format not in DECODERS:
            what = f"'{head.format}'" if head.format else "none given in the header"
            raise EventFileError(
                self.path, None, f"unsupported RAW event format {what} (EVT3, EVT21 and EVT2 are)"
            )
        return head

    @property
    def triggers(self) -> np.ndarray:
        return self._decoder.triggers

    def _read_chunk(self) -> np.ndarray | None:
        chunk = self._f.read(self.chunk_bytes)
        return self._decoder.decode(chunk) if chunk else None

    def _finish(self) -> None:
        self._decoder.finish()
