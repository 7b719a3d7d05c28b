"""Replaying MCAP recordings (docs/recording.md) into a graph."""
