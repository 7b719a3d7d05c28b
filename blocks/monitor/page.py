"""The monitor's page: plain HTML, vanilla JavaScript and canvas (``page.html``, no build)."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources


@lru_cache(maxsize=1)
def page_html() -> bytes:
    """The page's bytes (package data of ultrafine.blocks.monitor)."""
    return resources.files("ultrafine.blocks.monitor").joinpath("page.html").read_bytes()
