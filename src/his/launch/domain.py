"""A ROS_DOMAIN_ID of one's own on this machine: the first free id, held by a file lock.

A random id (the tests' old way) collides now and then when several suites or benchmarks
run on one machine. Two runs in one DDS domain see each other's samples (a lock-step plant
that "restarts from sample 0", a recorder with two runs in one bag). :func:`claim_domain`
takes an exclusive ``flock`` on ``/tmp/his-ros-domain-<id>.lock`` for the first id in the
range that no other process holds; the lock goes with the process (also on SIGKILL), so
nothing is left to clean up.

Domain ids: 0-232 are valid for the default RTPS port mapping on Linux (ports
7400 + 250 * id ...); 0 is ROS 2's default, so the range starts above it.
"""

import fcntl
import os
import tempfile
from pathlib import Path

DEFAULT_RANGE = (30, 230)

_held = {}      # domain id -> open lock file, kept for the life of the process


def claim_domain(lo=DEFAULT_RANGE[0], hi=DEFAULT_RANGE[1], lock_dir=None):
    """Return a domain id in ``[lo, hi)`` that no other process on this machine holds.

    The id stays claimed until the process exits or :func:`release_domain` is called.

    Raises
    ------
    RuntimeError
        Every id in the range is held.
    """
    lock_dir = Path(lock_dir or tempfile.gettempdir())
    start = lo + os.getpid() % (hi - lo)          # spread the first guesses
    for k in range(hi - lo):
        dom = lo + (start - lo + k) % (hi - lo)
        if dom in _held:
            continue
        fh = open(lock_dir / f'his-ros-domain-{dom}.lock', 'a')    # noqa: SIM115 (held)
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _held[dom] = fh
        return dom
    raise RuntimeError(f'every ROS_DOMAIN_ID in [{lo}, {hi}) is held by another process')


def release_domain(dom):
    """Give back a domain id claimed by :func:`claim_domain` (no-op if not held)."""
    fh = _held.pop(dom, None)
    if fh is not None:
        fh.close()
