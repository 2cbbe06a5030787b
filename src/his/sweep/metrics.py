"""The comparison metrics of one run, from its sampled histories (SI units).

One definition for ``his demo`` (histories read from the bags) and ``his sweep`` (histories
of the offline closed loop), so the two tables mean the same thing.
"""

import numpy as np

from his.control.supervisor import CONFIGS as CONFIG_NAMES  # CircuitConfig index order
from his.hydraulics.valves import sign_pattern


def response_metrics(dt, q, acc, fz, defl, power=None, config=None):
    """Peak and RMS metrics of one run.

    Parameters
    ----------
    dt : float
        Sample time (s).
    q : array_like, shape (N, 7)
        Body heave, pitch, roll (m, rad, rad; ISO 8855) and the four wheel heaves.
    acc : array_like, shape (N,)
        Body heave acceleration (m/s^2).
    fz : array_like, shape (N, 4)
        Tyre normal loads (N); the dynamic load is ``|F_z - F_z(0)|`` over the four wheels.
    defl : array_like, shape (N, 4)
        Suspension deflections (m).
    power : array_like, shape (N,), optional
        Actuator power on the car (W), ``f . s_dot``; control energy = the positive work.
    config : array_like of int, shape (N,), optional
        Valve configuration index of each sample (CONFIG_NAMES).

    Returns
    -------
    dict
        ``roll_peak``, ``roll_rms``, ``pitch_peak``, ``pitch_rms`` (rad),
        ``heave_acc_peak``, ``heave_acc_rms`` (m/s^2), ``tyre_load_peak``,
        ``tyre_load_rms`` (N), ``deflection_peak``, ``deflection_rms`` (m),
        ``control_energy`` (J), ``peak_power`` (W) and ``time_<config>`` (s) for every
        configuration (zero without ``config``).
    """
    q, acc = np.asarray(q, float), np.asarray(acc, float)
    fz, defl = np.asarray(fz, float), np.asarray(defl, float)
    dyn = np.abs(fz - fz[0])

    def rms(x):
        return float(np.sqrt(np.mean(np.square(x))))
    out = {'roll_peak': float(np.max(np.abs(q[:, 2]))), 'roll_rms': rms(q[:, 2]),
           'pitch_peak': float(np.max(np.abs(q[:, 1]))), 'pitch_rms': rms(q[:, 1]),
           'heave_acc_peak': float(np.max(np.abs(acc))), 'heave_acc_rms': rms(acc),
           'tyre_load_peak': float(np.max(dyn)), 'tyre_load_rms': rms(dyn),
           'deflection_peak': float(np.max(np.abs(defl))), 'deflection_rms': rms(defl),
           'control_energy': 0.0, 'peak_power': 0.0}
    if power is not None and len(power):
        p = np.asarray(power, float)
        out.update(control_energy=float(np.sum(np.clip(p, 0, None)) * dt),
                   peak_power=float(np.max(np.abs(p))))
    counts = np.zeros(len(CONFIG_NAMES))
    if config is not None and len(config):
        counts = np.bincount(np.asarray(config, int), minlength=len(CONFIG_NAMES))
    for name, c in zip(CONFIG_NAMES, counts, strict=True):
        out[f'time_{name}'] = float(c * dt)
    return out


def servo_flow_metrics(dt, strut_rate, config, area, flow_max, dp=None, pressure=None):
    """How far the strut motion asks the servo valve for more than its rated flow.

    In an active configuration the four cylinders are on the servo valve in the
    configuration's sign pattern; to hold any load pressure the valve must pass the flow
    the moving cylinders displace, ``q_load = a pattern . s_dot``
    (:meth:`his.hydraulics.pressure_unit.PressureControlUnit.derivatives_with_flow`).
    Above the rated flow the load volume is compressed and the cylinders lock in the
    pattern until the relief pressure, whatever the command. The pattern is the
    configuration's (the valves' ramp through a switch is not resolved).

    Parameters
    ----------
    dt : float
        Sample time (s).
    strut_rate : array_like, shape (N, 4)
        Strut deflection rates ``s_dot`` (m/s), FL, FR, RL, RR.
    config : array_like of int, shape (N,)
        Valve configuration index of each sample (CONFIG_NAMES).
    area : float or array_like, shape (4,)
        Effective cylinder area (m^2).
    flow_max : float
        Rated servo-valve flow (m^3/s).
    dp, pressure : array_like, shape (N,), optional
        Load pressure of the servo and the commanded pressure (Pa).

    Returns
    -------
    dict
        ``flow_demand_peak`` (-): the largest ``|q_load| / flow_max`` in an active
        configuration (0 when none is engaged); ``time_flow_saturated`` (s): time in an
        active configuration with ``|q_load| > flow_max``; ``servo_pressure_peak`` and
        ``command_pressure_peak`` (Pa), the largest ``|dp|`` and ``|pressure|`` (NaN when
        not given).
    """
    sd = np.asarray(strut_rate, float)
    cfg = np.asarray(config, int)
    if sd.ndim != 2 or sd.shape[1] != 4 or cfg.shape != (sd.shape[0],):
        raise ValueError(f'strut_rate {sd.shape} and config {cfg.shape}: expected (N, 4) '
                         'and (N,)')
    patterns = np.array([sign_pattern(name) for name in CONFIG_NAMES])      # (6, 4)
    q_load = np.sum(np.broadcast_to(np.asarray(area, float), (4,)) * patterns[cfg] * sd,
                    axis=1)
    demand = np.abs(q_load) / float(flow_max)
    active = np.any(patterns[cfg] != 0, axis=1)
    out = {'flow_demand_peak': float(np.max(demand[active])) if active.any() else 0.0,
           'time_flow_saturated': float(np.count_nonzero(active & (demand > 1.0)) * dt)}
    for key, x in (('servo_pressure_peak', dp), ('command_pressure_peak', pressure)):
        out[key] = float(np.max(np.abs(x))) if x is not None and len(x) else float('nan')
    return out
