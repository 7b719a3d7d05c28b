"""Markers of the runtime tests."""


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: runs real processes for several seconds (still part of CI)"
    )
