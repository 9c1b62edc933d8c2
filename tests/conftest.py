"""Shared pytest configuration."""


def pytest_configure(config):
    config.addinivalue_line("markers", "ray: needs Ray (the [ray] extra); starts a real local Ray cluster on loopback")
