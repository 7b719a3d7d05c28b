"""MCAP recordings: the writer, the reader, the remote recorder, the JSON mirror, inspect."""
