"""Decompressing AEDAT 4 packets (LZ4 or ZSTD frames), with the output capped."""

from __future__ import annotations

from pathlib import Path

from .errors import EventFileError

INSTALL = "pip install 'ultrafine[aedat4]'"
MAX_PACKET_BYTES = 1 << 28  # dv writes packets of kilobytes to a few megabytes


def decompressor(compression: str, path: Path):
    """A function bytes -> bytes for the file's packet compression (clear error if the
    package for it is missing). Output is capped: a damaged size field must not make the
    reader allocate gigabytes."""
    if compression == "none":
        return bytes
    try:
        if compression == "LZ4":
            from lz4.frame import LZ4FrameDecompressor

            def lz4(data: bytes) -> bytes:
                dec = LZ4FrameDecompressor()
                out = dec.decompress(data, max_length=MAX_PACKET_BYTES + 1)
                if not dec.eof:
                    raise ValueError("the LZ4 frame is cut short or too large")
                return out

            return lz4
        import zstandard

        def zstd(data: bytes) -> bytes:
            out = zstandard.ZstdDecompressor().stream_reader(data).read(MAX_PACKET_BYTES + 1)
            if len(out) > MAX_PACKET_BYTES:
                raise ValueError(f"more than {MAX_PACKET_BYTES} bytes")
            return out

        return zstd
    except ImportError:
        module = "lz4" if compression == "LZ4" else "zstandard"
        raise EventFileError(
            path, None, f"packets are {compression}-compressed and {module} is not installed: "
            f"{INSTALL}"
        ) from None  # fmt: skip
