"""Piezo stages: physical models and the simulated stage block."""
