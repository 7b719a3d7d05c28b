"""Graphs over several machines: the handshake, keys, link statistics and namespaces for tests."""
