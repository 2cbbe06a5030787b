"""The one check of a vehicle state sample (VehicleState: q, q_dot (7,), z_g, z_g_dot (4,)).

Used at every boundary where a sample enters the core: the MEM node
(:func:`his_ros.convert.state_arrays`), the controller (:class:`his.control.command.
SwitchedCommand`) and the bag analysis (:func:`his.analyze.bag_mem.read_states`).
"""

import numpy as np

from his.ranges import check_state_parts

N_Q = 7          #: 7-DOF coordinates (z_s, theta, phi, z_u1..4)
N_WHEELS = 4     #: road inputs (FL, FR, RL, RR)

#: Why a sample is unusable: an array of the wrong length / a NaN or Inf entry / a finite
#: value outside its physical range (:mod:`his.ranges`).
WRONG_SIZE, NON_FINITE, OUT_OF_RANGE = 'wrong_size', 'non_finite', 'out_of_range'


def check_state(q, q_dot, z_g, z_g_dot):
    """``(q, q_dot, z_g, z_g_dot)`` as float arrays, or ``(None, reason)`` if unusable.

    Parameters
    ----------
    q, q_dot : array_like, shape (7,)
        7-DOF displacements [m, rad, rad, m x4] and rates.
    z_g, z_g_dot : array_like, shape (4,)
        Road elevations (m) and rates (m/s).

    Returns
    -------
    tuple
        The four float arrays (no copy when they already are), or ``(None, reason)`` with
        reason :data:`WRONG_SIZE`, :data:`NON_FINITE` or :data:`OUT_OF_RANGE` (the physical
        ranges of :func:`his.ranges.check_state`, checked before any arithmetic).
    """
    q, qd = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
    zg, zgd = np.asarray(z_g, dtype=float), np.asarray(z_g_dot, dtype=float)
    if (q.shape, qd.shape, zg.shape, zgd.shape) != ((N_Q,), (N_Q,), (N_WHEELS,), (N_WHEELS,)):
        return None, WRONG_SIZE
    reason = check_state_parts(q, qd, zg, zgd)   # his.ranges.check_state of [q, q_dot]
    if reason is not None:
        return None, reason
    return q, qd, zg, zgd
