"""Fixtures of the fuzz suite: the node tests reuse the integration helpers (stackutil)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'integration'))
sys.path.insert(0, str(Path(__file__).resolve().parent))         # fuzzgen

from stackutil import in_domain, ros_env  # noqa: E402,F401  (fixtures)
