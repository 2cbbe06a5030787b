"""One case of a sweep: a deterministic offline closed-loop run and its metric row.

The run is the offline closed loop of the ROS stack (the same core objects the nodes call,
in their lock-step order), reached through :func:`offline_closed_loop`, the one place that
names it. The architectures map onto the stack's parameter files:

- ``passive``, ``anti_roll_bar``, ``passive_his``: ``config/closed_loop.yaml`` with the
  servo isolated (``actuation=False``) and ``plant.suspension`` = spring_damper,
  anti_roll_bar or passive_his;
- ``active_his``: ``config/closed_loop.yaml`` (single servo + directional valves under the
  valve supervisor);
- ``full_active``: ``config/closed_loop_full_active.yaml`` (four ideal force actuators,
  eq 5.1 blend).

A perturbation (:data:`his.sweep.study.PERTURBATIONS`) scales the plant's vehicle only; the
MEM and the controller keep the nominal vehicle and its gains. Workers import this module
and :mod:`his` only (no ROS) once the closed loop is in the core (his.sim.closed_loop).
"""

import tempfile
import time
import traceback
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from his.hydraulics.actuator import DEFAULT_AREA_M2
from his.hydraulics.pressure_unit import PressureLimits
from his.models import build_model
from his.params import load_vehicle
from his.params.vehicle import DATA_DIR
from his.sim.closed_loop import closed_loop
from his.sweep.metrics import response_metrics, servo_flow_metrics
from his.sweep.study import PERTURBATIONS, StudyError
from his.yamlio import load_yaml

SUSPENSION = {'passive': 'spring_damper', 'anti_roll_bar': 'anti_roll_bar',
              'passive_his': 'passive_his', 'active_his': 'spring_damper',
              'full_active': 'spring_damper'}
CONFIG_FILES = {'active_his': 'closed_loop.yaml', 'full_active': 'closed_loop_full_active.yaml'}


def offline_closed_loop(cfg, duration, actuation, scenario):
    """The offline closed loop (:func:`his.sim.closed_loop.closed_loop`): the same core
    objects the nodes run, called in a loop; the single place the sweep names it."""
    return closed_loop(cfg, duration=duration, actuation=actuation, scenario=scenario)


def base_configs(repo):
    """The stack parameter files the architectures run, parsed (read on the client)."""
    repo = Path(repo)
    return {arch: load_yaml(repo / 'config' / name, StudyError, 'stack parameter file')
            for arch, name in CONFIG_FILES.items()}


def perturbed_vehicle(vehicle, perturbation):
    """``vehicle`` (VehicleParams) with each perturbation's parameters scaled by 1 + x/100."""
    changes = {}
    for key, pct in perturbation.items():
        for name in PERTURBATIONS[key][0]:
            base = changes.get(name, vehicle[name])
            changes[name] = np.asarray(base, float) * (1.0 + pct / 100.0)
    return vehicle.with_values(**changes) if changes else vehicle


def _vehicle_file(name_or_path, vehicle, directory):
    """Write ``vehicle`` as a parameter file, the units of the file ``name_or_path``."""
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        path = DATA_DIR / f'{name_or_path}.yaml'
    doc = load_yaml(path, StudyError, 'vehicle parameter file')
    for key, entry in doc['parameters'].items():
        entry['value'] = np.asarray(vehicle[key], float).tolist()
    out = Path(directory) / f'{vehicle.name}.yaml'
    out.write_text(yaml.safe_dump(doc))
    return str(out)


def _seeded(scenario, seed):
    if 'seed' not in scenario.road:
        return scenario
    return replace(scenario, road={**scenario.road, 'seed': int(seed)})


def simulate_case(case, cfg):
    """Run one case; returns the closed-loop histories and the vehicle used (the plant's)."""
    from his.scenarios import load_scenario
    arch = case['architecture']
    sc = _seeded(load_scenario(case['scenario']), case['seed'])
    duration = min(float(case['duration_s']), sc.duration)
    nominal = load_vehicle(case['vehicle'])
    plant_vehicle = perturbed_vehicle(nominal, case['perturbation'])
    cfg = {k: {'ros__parameters': dict(v.get('ros__parameters', {}))} for k, v in cfg.items()}
    pp = cfg['plant']['ros__parameters']
    pp.update(suspension=SUSPENSION[arch], dt_s=float(case['dt_s']))
    active = arch in ('active_his', 'full_active')
    # the controller's model is the nominal car; a passive case runs no controller (the loop
    # still loads the stack file's gains, unused with the servo isolated)
    for block in ('mem', 'controller') if active else ('mem',):
        cfg.setdefault(block, {'ros__parameters': {}})['ros__parameters']['vehicle'] = \
            case['vehicle']
    with tempfile.TemporaryDirectory(prefix='his_sweep_') as tmp:
        pp['vehicle'] = case['vehicle']
        if plant_vehicle is not nominal:
            pp['vehicle'] = _vehicle_file(case['vehicle'], plant_vehicle, tmp)
        run = offline_closed_loop(cfg, duration, active, sc)
    return run, plant_vehicle


def case_metrics(run, vehicle, dt):
    """:func:`response_metrics` of a closed-loop run (histories of ``closed_loop``)."""
    model = build_model(vehicle)
    q, qd = run['q'], run['q_dot']
    acc = np.gradient(qd[:, 0], dt)                 # body heave acceleration (m/s^2)
    defl = model.corner_deflection(q)
    s_dot = model.corner_deflection(qd)             # strut rates (N, 4) [m/s]
    power = np.sum(run['f_servo'] * s_dot, axis=1)
    out = response_metrics(dt, q, acc, run['fz'], defl, power, run['config'])
    # the servo's flow demand: ActuatorModel's default cylinder and valve rating (the ones
    # the closed loop builds); for the unactuated architectures the configuration the
    # supervisor selected, as the time_<config> columns
    out.update(servo_flow_metrics(dt, s_dot, run['config'],
                                  DEFAULT_AREA_M2, PressureLimits().flow_max, run['dp'],
                                  run['pressure']))
    return out


def run_case(task):
    """Run one sweep task; never raises (a failure is a row with its error).

    Parameters
    ----------
    task : dict
        ``key``, ``case`` (:meth:`his.sweep.study.Study.cases`), ``config`` (the parsed
        stack parameter file of the architecture), ``metrics`` (names to keep).

    Returns
    -------
    dict
        ``key``, ``status`` ('ok' or 'failed'), ``error`` ('' or the exception and its
        traceback's last lines), ``wall_s`` and ``cpu_s`` (s, wall and CPU time of this
        worker process for the case), and the metrics (NaN when failed).
    """
    case = task['case']
    t0, c0 = time.perf_counter(), time.process_time()
    row = {'key': task['key'], 'status': 'ok', 'error': ''}
    try:
        run, vehicle = simulate_case(case, task['config'])
        values = case_metrics(run, vehicle, float(case['dt_s']))
        if not all(np.isfinite(values[m]) for m in task['metrics']):
            raise FloatingPointError('non-finite metric: the run diverged')
    except Exception as exc:      # noqa: BLE001 - recorded as a failed case, the study goes on
        values = {}
        tb = traceback.format_exc().strip().splitlines()
        row.update(status='failed', error=f'{type(exc).__name__}: {exc} | ' + ' / '.join(tb[-3:]))
    for m in task['metrics']:
        row[m] = float(values.get(m, float('nan')))
    row['wall_s'] = time.perf_counter() - t0
    row['cpu_s'] = time.process_time() - c0
    return row
