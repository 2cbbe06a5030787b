"""Fixtures of the integration tests (see stackutil.py)."""

import pytest
from stackutil import STARTED, in_domain, ros_env, stop_node  # noqa: F401  (fixtures)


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


@pytest.fixture(scope='module', autouse=True)
def _node_processes_stopped():
    """At the end of a test module, stop every node process it started and left running
    (a test that failed between ``start_node`` and its ``stop_node``): a leaked node would
    go on publishing into the domain, and use CPU, for the rest of the suite."""
    yield
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            stop_node(proc, timeout=10)
