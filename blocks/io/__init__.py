"""Blocks that bring events in and out: a camera, an event file, a file writer.

The file formats themselves are a plain library, ``ultrafine.drivers.eventfiles``.
"""
