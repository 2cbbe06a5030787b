"""``his demo``: the active-HIS closed loop against the passive car, side by side (issue 5).

1. ``stacks/closed_loop_demo.yaml``: plant (10-DOF car, passive HIS + servo valve +
   directional valves), mem_node, nn_node, valve_supervisor_node, hinf_controller_node and
   the recorder, each a separate process, in lock-step -> ``bags/demo_active``;
2. the same scenario, car and passive HIS with the servo isolated, through
   ``stacks/scenario_10dof.yaml`` (plant, mem_node, recorder) -> ``bags/demo_passive``;
3. prints the metrics of both bags side by side (:func:`run_metrics`) and writes the plots of
   both (``his plot``; the active one has the valve-configuration panel).

``--skip-run`` only compares existing bags. Metrics (SI): peak and RMS body roll and pitch
(rad), heave acceleration (m/s^2, SuspensionMeasurement.accel_vertical), tyre dynamic load
(N, |F_z - F_z(0)| over the four wheels), suspension deflection (m), control energy (J, the
positive work of the servo cylinders on the car) and peak hydraulic power (W). The servo
force is not a recorded topic: it is recomputed by replaying the recorded CircuitConfig and
ServoCommand, sample by sample, through the plant's own
:class:`his.hydraulics.actuator.ActuatorModel` (deterministic in lock-step: the same calls in
the same order as in the plant). The power is
``P_k = f_servo,k . s_dot_k`` (= dp * load flow), with the strut rates from the recorded
VehicleState.
"""

import json
import math
from pathlib import Path

import numpy as np

from his.errors import BagError, HisError
from his.params.vehicle import DEFAULT_VEHICLE

REPO_FILES = ('stacks/closed_loop_demo.yaml', 'config/closed_loop_demo.yaml',
              'stacks/scenario_10dof.yaml')

METRICS = (
    ('roll_peak', 'peak body roll', 'deg', 180 / math.pi),
    ('roll_rms', 'RMS body roll', 'deg', 180 / math.pi),
    ('pitch_peak', 'peak body pitch', 'deg', 180 / math.pi),
    ('pitch_rms', 'RMS body pitch', 'deg', 180 / math.pi),
    ('heave_acc_peak', 'peak heave acceleration', 'm/s^2', 1.0),
    ('heave_acc_rms', 'RMS heave acceleration', 'm/s^2', 1.0),
    ('tyre_load_peak', 'peak tyre dynamic load', 'kN', 1e-3),
    ('tyre_load_rms', 'RMS tyre dynamic load', 'kN', 1e-3),
    ('deflection_peak', 'peak suspension deflection', 'mm', 1e3),
    ('control_energy', 'control energy (servo work)', 'J', 1.0),
    ('peak_power', 'peak hydraulic power', 'W', 1.0),
    ('dp_peak', 'peak servo load pressure', 'bar', 1e-5),
)


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _read(path, topics):
    from his.bag import BagReader
    reader = BagReader(path)
    out = {t: [] for t in topics}
    have = [t for t in topics if t in reader.topics]
    for topic, _, msg in reader.decoded(topics=have):
        out[topic].append(msg)
    for topic in out:
        out[topic].sort(key=lambda m: m.sample_index if hasattr(m, 'sample_index') else 0)
    return out


def servo_replay(configs, commands, actuation):
    """Servo forces (N, 4) [N] and load pressure (N,) [Pa] of a recorded closed loop.

    Parameters
    ----------
    configs, commands : list of CircuitConfig, ServoCommand messages, one per sample index
    actuation : dict
        The plant's ``actuation`` parameters (architecture, hydraulics, timeout_s).
    """
    from his.hydraulics.actuator import ActuatorModel
    model = ActuatorModel(actuation.get('architecture', 'active_his'),
                          actuation.get('hydraulics', 'auto'), actuation.get('timeout_s', 0.05))
    cfg = {m.sample_index: m for m in configs}
    cmd = {m.sample_index: m for m in commands}
    n = len(cmd)
    if sorted(cmd) != list(range(n)) or not set(range(n)) <= set(cfg):
        raise BagError(f'the bag misses ServoCommand/CircuitConfig samples ({len(cmd)} '
                       f'commands, {len(cfg)} configurations): not a complete lock-step run')
    f, dp = np.zeros((n, 4)), np.zeros(n)
    for k in range(n):
        c, u = cfg[k], cmd[k]
        model.set_config(c.config, _stamp(c))
        model.set_command(_stamp(u), k, u.enabled, u.pressure, u.force)
        f[k] = model.forces(_stamp(u))
        dp[k] = model.dp
    return f, dp


def run_metrics(path, vehicle=DEFAULT_VEHICLE, actuation=None):
    """The comparison metrics (module docstring) of one bag, as a dict of SI numbers."""
    from his.models import build_model
    from his.params import load_vehicle
    topics = ('/his/vehicle_state', '/his/suspension_measurement', '/his/servo_command',
              '/his/circuit_config')
    m = _read(path, topics)
    states, meas = m['/his/vehicle_state'], m['/his/suspension_measurement']
    if not states or not meas:
        raise BagError(f'{path}: needs /his/vehicle_state and /his/suspension_measurement')
    t = np.array([_stamp(s) for s in states])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    q = np.array([s.q for s in states])
    qd = np.array([s.q_dot for s in states])
    fz = np.array([s.tyre_normal_load for s in states])
    acc = np.array([s.accel_vertical for s in meas])
    defl = np.array([s.deflection for s in meas])
    from his.sweep.metrics import response_metrics
    power = configs = None
    dp = np.zeros(1)
    cmds, cfgs = m['/his/servo_command'], m['/his/circuit_config']
    if actuation is not None and actuation.get('enabled') and cmds:
        f, dp = servo_replay(cfgs, cmds, actuation)
        s_dot = build_model(load_vehicle(vehicle)).corner_deflection(qd)[:len(f)]
        power = np.sum(f * s_dot, axis=1)
        configs = [c.config for c in cfgs]
    out = {'samples': len(t), 'duration_s': float(t[-1] - t[0]),
           'dp_peak': float(np.max(np.abs(dp)))}
    out.update(response_metrics(dt, q, acc, fz, defl, power, configs))
    if configs is not None:
        from his.plot.valves import CONFIG_NAMES
        out['config_time_s'] = {CONFIG_NAMES[i]: round(configs.count(i) * dt, 3)
                                for i in sorted(set(configs))}
    return out


def format_table(active, passive):
    """The side-by-side table (text)."""
    lines = [f'{"metric":32s} {"passive":>12s} {"active HIS":>12s} {"change":>9s}  unit']
    for key, label, unit, scale in METRICS:
        a, p = active[key] * scale, passive[key] * scale
        change = f'{100 * (a / p - 1):+8.1f}%' if p > 0 else f'{"":>9s}'
        lines.append(f'{label:32s} {p:12.4g} {a:12.4g} {change}  {unit}')
    if 'config_time_s' in active:
        lines.append('valve configuration time (s): ' + ', '.join(
            f'{k} {v:g}' for k, v in active['config_time_s'].items()))
    return '\n'.join(lines)


def _demo(args):
    from his.yamlio import load_yaml
    repo = Path(args.repo)
    cfg_path = repo / 'config' / 'closed_loop_demo.yaml'
    cfg = load_yaml(cfg_path, what='params file')
    plant = cfg['plant']['ros__parameters']
    active_bag = Path(args.active or repo / cfg['recorder']['ros__parameters']['bag_path'])
    passive_bag = Path(args.passive or active_bag.parent / 'demo_passive')
    if not args.skip_run:
        from his.launch import load_stack, run_stack
        code = run_stack(load_stack(repo / 'stacks' / 'closed_loop_demo.yaml'),
                         [f'recorder.bag_path={active_bag}'])
        if code != 0:
            raise HisError(f'the closed-loop stack failed (exit {code})')
        code = run_stack(load_stack(repo / 'stacks' / 'scenario_10dof.yaml'), [
            f'plant.scenario={plant["scenario"]}', f'plant.duration_s={plant["duration_s"]}',
            f'plant.suspension={plant.get("suspension", "spring_damper")}',
            f'plant.his_working_pressure_pa={plant.get("his_working_pressure_pa", 2e6)}',
            f'recorder.bag_path={passive_bag}'])
        if code != 0:
            raise HisError(f'the passive stack failed (exit {code})')
    active = run_metrics(active_bag, plant.get('vehicle', DEFAULT_VEHICLE),
                         plant.get('actuation', {}))
    passive = run_metrics(passive_bag, plant.get('vehicle', DEFAULT_VEHICLE), None)
    if args.json:
        print(json.dumps({'scenario': plant['scenario'], 'active': active,
                          'passive': passive}, indent=2))
    else:
        print(f'\n{plant["scenario"]}, {plant.get("suspension")} suspension, '
              f'{active["duration_s"]:.3f} s: passive = servo isolated, active HIS = closed '
              f'loop ({active_bag.name} vs {passive_bag.name})')
        print(format_table(active, passive))
    if not args.no_plots:
        from his.plot import plot_bag
        for bag in (active_bag, passive_bag):
            for png in plot_bag(bag):
                print(png)
    return 0


def register(subparsers):
    """Add the ``demo`` command."""
    parser = subparsers.add_parser(
        'demo', help='run the active-HIS closed loop and the passive car, compare them',
        description='Run stacks/closed_loop_demo.yaml (every node a process, lock-step) and '
                    'the passive reference, print passive vs active-HIS metrics side by side '
                    'and write the plots of both bags (docs/closed-loop-demo.md).')
    parser.add_argument('--skip-run', action='store_true',
                        help='only compare (and plot) existing bags')
    parser.add_argument('--active', metavar='BAG', default=None,
                        help='active bag (default the recorder bag_path of the demo config)')
    parser.add_argument('--passive', metavar='BAG', default=None,
                        help='passive bag (default demo_passive beside the active one)')
    parser.add_argument('--repo', default=str(Path(__file__).resolve().parents[3]),
                        help='repository root holding stacks/ and config/')
    parser.add_argument('--json', action='store_true', help='print the metrics as JSON')
    parser.add_argument('--no-plots', action='store_true', help='do not write the PNGs')
    parser.set_defaults(func=_demo)
