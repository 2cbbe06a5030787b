"""Fixtures of the integration tests (see stackutil.py)."""

from stackutil import in_domain, ros_env  # noqa: F401  (fixtures)
