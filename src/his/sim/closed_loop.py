"""The closed loop of stacks/closed_loop.yaml computed in one process, without ROS.

The same core objects the nodes call, in the lock-step order of the stack, sample by sample:

1. plant sample k (:class:`his.sim.plants.Car10Plant`, built by the plant node's
   :func:`his.sim.plants.build_plant`) at ``t_k = k dt``;
2. MEM of state k (``MotionModeEnergy.compute_one``, as mem_node);
3. supervisor update at ``t_k`` (``ValveSupervisor``, as valve_supervisor_node with
   ``update_on: mode_energy``; the controller heartbeat is healthy throughout);
4. controller command k from state k and the inputs of sample k-1
   (:class:`his.control.command.SwitchedCommand`, the rule hinf_controller_node runs with
   ``lockstep_ack``); sample 0 has no sample k-1: its command is disabled;
5. plant: configuration k and command k into the
   :class:`his.hydraulics.actuator.ActuatorModel` (the plant node's actuator),
   ``f = forces(t_k, s_dot_k)`` held over the step to k+1 (``s_dot_k`` the strut rates of
   state k: the flow-limited servo, as the node; for ``full_active`` the ideal force
   actuators, ``f`` = the command's forces).

Every default is the one the nodes' parameter specs read (``PLANT_DEFAULTS``,
:data:`his.hydraulics.actuator.ACTUATION_DEFAULTS`, :data:`his.control.command.DEFAULTS`,
:class:`his.control.supervisor.SupervisorParams`, the MEM thresholds of :mod:`his.mem`).
Used by tests/integration/closed_loop/test_closed_loop*.py (the ROS run must equal it) and by
``his demo``. The NN eta source (``eta_source: nn``) is not covered (NotImplementedError).
"""

from dataclasses import fields

import numpy as np

from his.control.command import DEFAULTS as COMMAND_DEFAULTS
from his.control.command import ConfigInput, SwitchedCommand, eta_from_mem
from his.control.gains import CONTROL_MODES, load_gains, shipped_gains_path
from his.control.supervisor import CONFIGS, SupervisorParams, ValveSupervisor
from his.hydraulics.actuator import ACTUATION_DEFAULTS, ActuatorModel
from his.mem import MotionModeEnergy
from his.mem.energy import DEFAULT_ALPHA_J, DEFAULT_BETA_J
from his.models import build_model
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE
from his.scenarios import load_scenario
from his.sim.plants import PLANT_DEFAULTS, build_plant, circuit_gauge_pressures

#: The supervisor parameters a closed_loop.yaml ``supervisor`` block may set.
SUPERVISOR_KEYS = tuple(f.name for f in fields(SupervisorParams)
                        if f.name != 'required_heartbeats')

ROWS = ('t', 'q', 'q_dot', 'z_g', 'fz', 'pressure', 'enabled', 'config', 'pressure_scale',
        'f_servo', 'dp', 'ratio', 'energy', 'circuit_pressure', 'force', 'eta', 'saturated')


def stamp_s(t):
    """A time (s) through a ROS stamp (ns integer, then sec + nanosec * 1e-9), as the nodes."""
    ns = round(t * 1e9)
    return ns // 10 ** 9 + (ns % 10 ** 9) * 1e-9


def closed_loop(cfg, duration=None, actuation=None, scenario=None):
    """Run the closed loop of a closed_loop.yaml parameter mapping offline.

    Parameters
    ----------
    cfg : dict
        The parsed parameter file (``{node: {'ros__parameters': {...}}}``) with blocks
        ``plant``, ``mem``, ``supervisor`` and ``controller``; nested keys as in YAML.
    duration : float, optional
        Simulated time (s); default ``plant.duration_s`` (< 0: the scenario's).
    actuation : bool, optional
        Override ``plant.actuation.enabled`` (False = the passive car, same suspension).
    scenario : str, optional
        Override ``plant.scenario``.

    Returns
    -------
    dict of ndarray
        ``t`` (N,) s, ``q``, ``q_dot`` (N, 7), ``z_g`` (N, 4), ``fz`` (N, 4) N, ``pressure``
        (N,) Pa commanded, ``enabled`` (N,) bool, ``config`` (N,) CircuitConfig index,
        ``pressure_scale`` (N,), ``f_servo`` (N, 4) N applied over the step from sample k,
        ``dp`` (N,) Pa servo load pressure, ``ratio``, ``energy`` (N, 7) MEM,
        ``circuit_pressure`` (N, 2) Pa gauge as the plant publishes it with sample k,
        ``force`` (N, 4) N commanded (full_active; zeros for active_his), ``eta`` (N, 4)
        blend weights of command k (CONTROL_MODES order), ``saturated`` (N,) bool.
    """
    def block(name):
        return cfg.get(name, {}).get('ros__parameters', {})
    pp, mp, sp, cp = block('plant'), block('mem'), block('supervisor'), block('controller')
    act_cfg = {**ACTUATION_DEFAULTS, **pp.get('actuation', {})}
    enabled = bool(act_cfg['enabled'] if actuation is None else actuation)
    dt = float(pp.get('dt_s', PLANT_DEFAULTS['dt_s']))
    sc = load_scenario(scenario or pp['scenario'])
    if duration is None:
        duration = float(pp.get('duration_s', PLANT_DEFAULTS['duration_s']))
        duration = sc.duration if duration < 0 else duration
    duration = float(duration)
    vehicle = load_vehicle(pp.get('vehicle', DEFAULT_VEHICLE))
    plant, _ = build_plant(vehicle, '10dof', sc, {}, dt, None, duration,
                           pp.get('suspension', PLANT_DEFAULTS['suspension']),
                           pp.get('his_working_pressure_pa',
                                  PLANT_DEFAULTS['his_working_pressure_pa']))
    alpha = float(mp.get('alpha_J', DEFAULT_ALPHA_J))
    mem = MotionModeEnergy(build_model(load_vehicle(mp.get('vehicle', DEFAULT_VEHICLE))),
                           alpha=alpha, beta=mp.get('beta_J', DEFAULT_BETA_J))
    params = SupervisorParams(**{k: sp[k] for k in SUPERVISOR_KEYS if k in sp},
                              required_heartbeats=())
    arch = cp.get('architecture', 'active_his')
    if arch not in ('active_his', 'full_active'):
        raise ValueError(f'controller architecture {arch!r}; expected active_his or full_active')
    if arch == 'full_active' and cp.get('eta_source', 'mem') != 'mem':
        raise NotImplementedError('the offline loop covers eta_source mem only')
    if act_cfg['architecture'] != arch and enabled:
        raise ValueError(f"plant actuation.architecture {act_cfg['architecture']!r} "
                         f'differs from the controller architecture {arch!r}')
    gfile = cp.get('gains_file', 'shipped')
    cvehicle = cp.get('vehicle', DEFAULT_VEHICLE)
    gains = load_gains(shipped_gains_path(arch, cvehicle) if gfile == 'shipped' else gfile,
                       vehicle=cvehicle, architecture=arch)
    rule = SwitchedCommand(gains, cp.get('use_supervisor', True),
                           COMMAND_DEFAULTS.settings(**cp))
    act = ActuatorModel(act_cfg['architecture'], act_cfg['hydraulics'], act_cfg['timeout_s'],
                        flow_limited=act_cfg['flow_limited'])
    n = int(round(duration / dt)) + 1
    rows = {k: [] for k in ROWS}
    sup = None
    s = plant.sample()
    for k in range(n):
        t = stamp_s(s.t)
        t_ns = round(s.t * 1e9)
        ms = mem.compute_one(np.r_[s.q7, s.q7_dot], s.z_g)
        if sup is None:
            sup = ValveSupervisor(params, t0=t)
        sup.on_mode_energy(t, ms.ratio, ms.energy, alpha)
        sup.on_controller_status(t, '')
        out = sup.update(max(t, sup.time))
        cfg_k, eta_k, _ = rule.inputs_for(k, lockstep=True)
        if eta_k is None and not rule.active_his and k > 0:
            eta_k = rule.etas.latest       # the node: the newest after lockstep_wait_s
        u, sat, _, _, eta = rule.command(t_ns, s.q7, s.q7_dot, s.z_g, s.z_g_dot, cfg_k, eta_k)
        on = u is not None
        eta = np.zeros(len(CONTROL_MODES)) if eta is None or not on else eta
        pressure = float(u[0]) if on and rule.active_his else 0.0
        force = u if on and not rule.active_his else np.zeros(4)
        config = CONFIGS.index(out.config)
        rule.add_config(k, ConfigInput(t, config, bool(out.switching),
                                       float(out.pressure_scale)))
        eta_mem = eta_from_mem(ms.ratio)
        if eta_mem is not None:            # the node drops non-finite ratios
            rule.add_eta(k, t, eta_mem)
        # what the plant publishes with sample k: passive HIS circuits now, dp of the last step
        pc = circuit_gauge_pressures(plant, act if enabled else None)
        pc = np.zeros(2) if pc is None else pc
        f = np.zeros(4)
        if enabled:
            act.set_config(config, t)
            act.set_command(t, k, on, pressure, force)
            f = act.forces(t, plant.strut_rates())   # flow-limited servo, as the node
        for key, val in (('t', s.t), ('q', s.q7), ('q_dot', s.q7_dot), ('z_g', s.z_g),
                         ('fz', s.fz), ('pressure', pressure), ('enabled', on),
                         ('config', config), ('pressure_scale', out.pressure_scale),
                         ('f_servo', f), ('dp', act.dp if enabled else 0.0),
                         ('ratio', ms.ratio), ('energy', ms.energy),
                         ('circuit_pressure', pc), ('force', force), ('eta', eta),
                         ('saturated', bool(sat))):
            rows[key].append(np.array(val, copy=True))
        if k + 1 < n:
            s = plant.step(f_act=f if enabled else None)
    return {k: np.array(v) for k, v in rows.items()}
