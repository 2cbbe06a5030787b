"""Physical ranges of every input channel the nodes accept (VehicleState,
SuspensionMeasurement, and the ModeEnergy / ModeRatioEstimate inputs of the supervisor).

A value outside its range is not a measurement of a road vehicle: it is a fault of the
producer (a unit error, uninitialised memory, a corrupted frame). It is rejected *before* the
arithmetic, so a finite but absurd value (1e300, 1e154) cannot overflow to ``inf`` in an
energy (``m v^2 / 2`` with ``v = 1e154`` is already ``inf``), and NaN/Inf are rejected by
the same comparison (a NaN is inside no range). The bounds are deliberately generous: they
are an order of magnitude or more beyond anything the 7-DOF model or the rig can produce, so
a real sample is never rejected, while any value that would make an output non-finite is.

Justification of each bound (SI units, ISO 8855 axes):

========================  =========  =====================================================
channel                   bound      why
========================  =========  =====================================================
heave / wheel travel      +-10 m     7-DOF coordinates are deviations from static
                                     equilibrium; the SUV of thesis Table 3.2 has ~0.2 m of
                                     wheel travel, the rig +-76 mm (Table 6.2).
pitch / roll angle        +-pi/2     beyond 90 deg the body has overturned.
vertical velocities       +-100 m/s  a drop from 500 m; thesis road inputs give < 2 m/s.
angular rates             +-100 rad/s  ~16 rev/s; body rates are < 5 rad/s.
road elevation z_g        +-10 m     profile deviation under a wheel (ISO 8608 class H
                                     roads stay within +-0.5 m).
road velocity z_g_dot     +-100 m/s  as the vertical velocities.
deflection                +-1 m      suspension deflection; travel is ~0.2 m.
accelerations             +-1000 m/s^2  ~100 g; hub accelerations on potholes are ~30 g.
circuit pressure          +-1 GPa    ten times the burst pressure of hydraulic hose; the
                                     supervisor's pressure_limit_pa goes up to 1 GPa.
actuator force            +-1 MN     25 times the rated 40 kN of the rig's actuators.
mode energy               0..1e9 J   the kinetic energy of a 2 t body at 1000 m/s.
mode ratio                0..1       a fraction (eq 3.16), with 1e-9 round-off slack.
========================  =========  =====================================================
"""

import math

import numpy as np

#: (low, high) per channel, in SI units; see the module docstring for each bound.
DISPLACEMENT_M = (-10.0, 10.0)
ANGLE_RAD = (-math.pi / 2, math.pi / 2)
VELOCITY_M_S = (-100.0, 100.0)
RATE_RAD_S = (-100.0, 100.0)
ROAD_M = (-10.0, 10.0)
DEFLECTION_M = (-1.0, 1.0)
ACCEL_M_S2 = (-1000.0, 1000.0)
PRESSURE_PA = (-1e9, 1e9)
FORCE_N = (-1e6, 1e6)
ENERGY_J = (0.0, 1e9)
RATIO = (-1e-9, 1.0 + 1e-9)

_BODY = {'z_s': DISPLACEMENT_M, 'theta': ANGLE_RAD, 'phi': ANGLE_RAD}
_BODY_RATE = {'z_s': VELOCITY_M_S, 'theta': RATE_RAD_S, 'phi': RATE_RAD_S}


def state_bounds(dof_names=('z_s', 'theta', 'phi', 'z_u1', 'z_u2', 'z_u3', 'z_u4')):
    """Bounds (low (2n,), high (2n,)) of ``X = [q, q_dot]`` for the coordinates ``dof_names``.

    Body coordinates take their own bounds; every other coordinate (wheel ``z_u*``) is a
    vertical displacement.
    """
    pos = [_BODY.get(n, DISPLACEMENT_M) for n in dof_names]
    vel = [_BODY_RATE.get(n, VELOCITY_M_S) for n in dof_names]
    lo = np.array([b[0] for b in pos + vel])
    hi = np.array([b[1] for b in pos + vel])
    return lo, hi


_STATE_LO, _STATE_HI = state_bounds()
#: bounds of [X (14,), z_g (4,), z_g_dot (4,)] in one array: one comparison per sample
_ALL_LO = np.concatenate([_STATE_LO, np.full(4, ROAD_M[0]), np.full(4, VELOCITY_M_S[0])])
_ALL_HI = np.concatenate([_STATE_HI, np.full(4, ROAD_M[1]), np.full(4, VELOCITY_M_S[1])])


def within(values, bounds):
    """Elementwise: ``values`` inside ``bounds`` (low, high); NaN is never inside."""
    v = np.asarray(values, dtype=float)
    lo, hi = bounds
    with np.errstate(invalid='ignore'):
        return (v >= lo) & (v <= hi)


def check_state(X, z_g, z_g_dot):
    """Reason a 7-DOF state is unusable, or None.

    Parameters
    ----------
    X : array_like, shape (14,)
        ``[q, q_dot]`` in the order ``z_s, theta, phi, z_u1..z_u4`` (m, rad, m/s, rad/s).
    z_g, z_g_dot : array_like, shape (4,)
        Road elevation (m) and its rate (m/s) under each wheel.

    Returns
    -------
    None, ``'non_finite'`` (a NaN or Inf) or ``'out_of_range'`` (finite but outside its
    physical range).
    """
    return check_state_parts(X, z_g, z_g_dot)


def check_state_parts(*parts):
    """:func:`check_state` of the parts of ``[X (14,), z_g (4,), z_g_dot (4,)]`` in that
    order, e.g. ``(q, q_dot, z_g, z_g_dot)``: one concatenation, one comparison."""
    v = np.concatenate(parts, dtype=float)
    if v.shape == _ALL_LO.shape and ((v >= _ALL_LO) & (v <= _ALL_HI)).all():   # NaN fails
        return None
    if not np.isfinite(v).all():
        return 'non_finite'
    return 'out_of_range'


def channel_ok(values, valid, bounds):
    """``valid`` (bool array) and-ed with ``values`` inside ``bounds``: the usable channels."""
    return np.asarray(valid, dtype=bool) & within(values, bounds)


def check_mode_energy(ratio7, energy7, alpha):
    """Reason a ModeEnergy sample is unusable as supervisor/controller input, or None.

    ``ratio7`` (7,) in [0, 1], ``energy7`` (7,) in [0, 1e9] J, ``alpha`` in (0, 1e9] J.
    """
    r, e = np.asarray(ratio7, dtype=float), np.asarray(energy7, dtype=float)
    if r.shape != (7,) or e.shape != (7,):
        return 'wrong_size'
    if not (np.isfinite(r).all() and np.isfinite(e).all() and math.isfinite(alpha)):
        return 'non_finite'
    if not (within(r, RATIO).all() and within(e, ENERGY_J).all() and 0 < alpha <= ENERGY_J[1]):
        return 'out_of_range'
    return None


def check_ratio_estimate(bounce, pitch, roll, energy):
    """Reason a ModeRatioEstimate is unusable (ratios in [0, 1], energy in [0, 1e9] J), or
    None."""
    vals = (bounce, pitch, roll, energy)
    if not all(math.isfinite(v) for v in vals):
        return 'non_finite'
    if not (within((bounce, pitch, roll), RATIO).all() and within(energy, ENERGY_J)):
        return 'out_of_range'
    return None


def all_finite(*values):
    """True if every value (scalars or arrays) is finite: the last check of an output."""
    return all(bool(np.isfinite(np.asarray(v, dtype=float)).all()) for v in values)
