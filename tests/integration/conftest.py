"""Fixtures of the integration tests (see stackutil.py)."""

import pytest
from stackutil import in_domain, ros_env  # noqa: F401  (fixtures)


@pytest.fixture(autouse=True)
def _rclpy_context_released():
    """After every test, shut down rclpy's default context if the test left it up (a
    failed assertion between ``rclpy.init()`` and its shutdown): otherwise every later
    test's ``rclpy.init()`` fails with "Context.init() must only be called once"."""
    yield
    try:
        import rclpy
    except ImportError:
        return
    rclpy.try_shutdown()
