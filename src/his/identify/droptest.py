"""Simulated drop tests (thesis §7.2.3) of the 10-DOF car, measured through sensor models.

The scenarios ``drop_bounce``, ``drop_roll`` and ``drop_pitch`` (his/data/scenarios) drop
all four wheels, one side or one axle off blocks (:class:`his.road.drop.DropRoad`). The
car carries an anti-roll device: ``none``, ``anti_roll_bar``
(:class:`his.hydraulics.AntiRollBar`, Table 7.5's 16.5 kN m/rad) or ``his``
(:class:`his.hydraulics.passive_his.ReducedPassiveHIS` at a working pressure), driven
through the 10-DOF car's actuator hook (:class:`his.control.studies.HydraulicActuator`).

The true channels are those of ``SuspensionMeasurement`` (names of the CSV format,
:mod:`his.sensors.csvfmt`) plus the sill accelerometers of thesis Figure 7.4 (locations 1
and 2: vertical, at the CG's x station, y = +-half track); the measured ones pass through
:class:`his.sensors.SensorSet`.
"""

import dataclasses

import numpy as np

from his.errors import ParameterError
from his.hydraulics import AntiRollBar
from his.hydraulics.passive_his import P_ATM, HISParams, ReducedPassiveHIS, roll_stiffness
from his.identify.records import DropRecord
from his.models import build_model
from his.models import car10dof_kernel as kernel
from his.models.car10dof import Q7, CarInputs
from his.params import VehicleParams, load_vehicle
from his.scenarios import load_scenario
from his.sensors import SensorSet
from his.sim.car10dof_sim import simulate
from his.sim.suspension import SuspensionCoupling

DEVICES = ('none', 'anti_roll_bar', 'his')
DROP_SCENARIOS = {'bounce': 'drop_bounce', 'roll': 'drop_roll', 'pitch': 'drop_pitch'}


def device_system(device, vehicle, pressure_bar=20.0):
    """The suspension system of an anti-roll device on a full-car vehicle.

    Returns
    -------
    system or None
        None for ``'none'``.
    """
    if device == 'none':
        return None
    if device == 'anti_roll_bar':
        return AntiRollBar(half_track_front=float(vehicle['t_f']),
                           half_track_rear=float(vehicle['t_r']))
    if device == 'his':
        p = float(pressure_bar)
        if not (np.isfinite(p) and 1.0 <= p <= 200.0):
            raise ParameterError(f'HIS pressure {pressure_bar!r} bar must be in [1, 200] bar')
        half = 0.5 * float(vehicle['t_f'] + vehicle['t_r'])
        return ReducedPassiveHIS(HISParams(working_pressure=p * 1e5, half_track=half))
    raise ParameterError(f'anti-roll device {device!r} unknown; expected one of {DEVICES}')


def added_roll_stiffness(device, vehicle, pressure_bar=20.0):
    """The project's static roll stiffness of a device (N m/rad): bar rates, or
    :func:`his.hydraulics.passive_his.roll_stiffness` (docs/hydraulics.md)."""
    system = device_system(device, vehicle, pressure_bar)
    if system is None:
        return 0.0
    if device == 'anti_roll_bar':
        return float(system.k.sum())
    return roll_stiffness(system)


class _RecordingActuator:
    """:class:`his.sim.suspension.SuspensionCoupling` that also keeps the forces it held
    and the circuit pressures."""

    def __init__(self, car, model, system, dt):
        self.inner = SuspensionCoupling(car, model, system, dt)
        self.pressures, self.f = [], []

    def __call__(self, t, x):
        system = self.inner.system
        if hasattr(system, '_full'):
            _, sd = self.inner.strut(x)
            self.pressures.append(system._full(self.inner.xh, sd)[0][:2])
        f = self.inner(t, x)
        self.f.append(f)
        return f

    @property
    def forces(self):
        return np.array(self.f)


def true_channels(car, traj, f_act=None, pressures=None):
    """The true measurement channels of a 10-DOF trajectory.

    Parameters
    ----------
    car : Car10DOF
    traj : Car10DOFTrajectory
    f_act : ndarray (N - 1, 4) or (N, 4), optional
        Device forces held over each step (N).
    pressures : ndarray (N - 1, 2) or (N, 2), optional
        Absolute circuit pressures (Pa); written gauge.

    Returns
    -------
    dict of str -> ndarray (N,)
    """
    n = len(traj.t)

    def full(a, width):
        if a is None or len(a) == 0:
            return np.zeros((n, width))
        a = np.asarray(a, dtype=float)
        return np.vstack([a, np.repeat(a[-1:], n - len(a), axis=0)]) if len(a) < n else a

    fa = full(f_act, 4)
    u = car.pack_inputs(traj.delta_sw, traj.ax_demand, traj.z_g, traj.z_g_dot, fa)
    dx = _derivatives(car, traj.x, u)
    q = traj.x[:, Q7]
    wx, wy = car.wheel_x, car.wheel_y
    defl = (q[:, [0]] - np.outer(np.sin(q[:, 1]), wx) + np.outer(np.sin(q[:, 2]), wy)
            - q[:, 3:7])
    half = 0.5 * (abs(wy[0]) + abs(wy[2]))
    out = {f'deflection_{i + 1}': defl[:, i] for i in range(4)}
    out.update({f'hub_accel_{i + 1}': dx[:, 16 + i] for i in range(4)})
    out.update(accel_vertical=dx[:, 13], accel_lateral=traj.ay.copy(),
               accel_longitudinal=traj.ax.copy(), roll_rate=traj.x[:, 15].copy(),
               pitch_rate=traj.x[:, 14].copy(),
               sill_accel_left=dx[:, 13] + half * dx[:, 15],
               sill_accel_right=dx[:, 13] - half * dx[:, 15])
    if pressures is not None and len(pressures):
        p = full(pressures, 2) - P_ATM
        out.update(circuit_pressure_1=p[:, 0], circuit_pressure_2=p[:, 1])
    else:
        out.update(circuit_pressure_1=np.full(n, np.nan), circuit_pressure_2=np.full(n, np.nan))
    return out


def _derivatives(car, x, u):
    """State derivatives (N, 24) at states x (N, 24) and kernel input rows u (N, 14)."""
    if car.kernel is None:
        return np.array([car.derivatives(0.0, xk, CarInputs(float(uk[0]), float(uk[1]),
                                                             uk[2:6], uk[6:10], uk[10:14]))
                         for xk, uk in zip(x, u, strict=True)])
    x, u = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float)
    dx, aux = np.empty_like(x), np.empty((len(x), kernel.N_AUX))
    car.kernel.eval_many(kernel.ptr(car._p), len(x), kernel.ptr(x), kernel.ptr(u),
                         kernel.ptr(dx), kernel.ptr(aux))
    return dx


def run_drop(kind='bounce', *, vehicle=None, height=None, device=None, pressure_bar=None,
             duration=None, dt=None, sensors=None, seed=0, side=None, axle=None):
    """Simulate a drop test and measure it.

    Parameters
    ----------
    kind : {'bounce', 'roll', 'pitch'} or str
        Drop pattern, or a scenario name / YAML path whose road is a drop.
    vehicle : VehicleParams or str, optional
        Default: the scenario's (the SUV).
    height : float, optional
        Block height (m); default the scenario's (30 mm).
    device : {'none', 'anti_roll_bar', 'his'}, optional
        Default: the scenario's ``analysis.device``.
    pressure_bar : float, optional
        HIS working pressure (bar); default the scenario's ``analysis.his_pressure_bar``.
    duration, dt : float, optional
        Simulated time and step (s); default the scenario's (5 s, 1 ms).
    sensors : SensorSet, optional
        Default: the datasheet defaults seeded with ``seed``.
    seed : int
    side, axle : str, optional
        Override the roll drop's side / the pitch drop's axle.

    Returns
    -------
    DropRecord
    """
    sc = load_scenario(DROP_SCENARIOS.get(kind, kind))
    if sc.road.get('type') != 'drop':
        raise ParameterError(f'scenario {sc.name}: road type {sc.road.get("type")!r} is not a '
                             'drop test')
    road_cfg = dict(sc.road)
    for key, val in (('height_m', height), ('side', side), ('axle', axle)):
        if val is not None:
            road_cfg[key] = val
    sc = dataclasses.replace(sc, road=road_cfg)
    device = device or sc.analysis.get('device', 'none')
    pressure_bar = float(pressure_bar if pressure_bar is not None
                         else sc.analysis.get('his_pressure_bar', 20.0))
    vp = vehicle if isinstance(vehicle, VehicleParams) else load_vehicle(vehicle or sc.vehicle)
    car, road, driver, speed, duration = sc.build(vp, dt, '10dof', duration)
    dt = sc.dt if dt is None else float(dt)
    system = device_system(device, vp, pressure_bar)
    act = None if system is None else _RecordingActuator(car, build_model(vp), system, dt)
    traj = simulate(car, road, driver, speed, duration, dt=dt, actuator=act)
    truth = true_channels(car, traj, None if act is None else act.forces,
                          None if act is None else np.array(act.pressures))
    sensors = sensors if sensors is not None else SensorSet(seed=seed)
    measured = sensors.measure(truth, 1.0 / dt)
    meta = {'kind': road.kind, 'device': device,
            'his_pressure_bar': pressure_bar if device == 'his' else '',
            'vehicle': vp.name, 'vehicle_digest': vp.digest()[:16],
            'height_m': road.height, 'free_from_s': road.end, 'seed': sensors.seed,
            'dt_s': dt, 'sensors': 'ideal' if sensors.ideal else 'default',
            'source': f'simulated: scenario {sc.name}, 10-DOF car'}
    return DropRecord(traj.t.copy(), measured, truth, meta)
