"""The live view for the operator: a monitor block that serves a web page (docs/monitor.md)."""
