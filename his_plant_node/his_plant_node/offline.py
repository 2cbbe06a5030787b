"""The closed loop of stacks/closed_loop.yaml computed in one process, without ROS.

The same core pieces the nodes run, in the lock-step order of the stack, sample by sample:

1. plant sample k (``Car10Plant``, the plant node's plant) at ``t_k = k dt``;
2. MEM of state k (``MotionModeEnergy.compute_one``, as mem_node);
3. supervisor update at ``t_k`` (``ValveSupervisor``, as valve_supervisor_node with
   ``update_on: mode_energy``; the controller heartbeat is healthy throughout);
4. controller command k from state k and the inputs of sample k-1 (eq 5.1,
   ``state_feedback``, as hinf_controller_node with ``lockstep_ack``), by architecture:

   - ``active_his``: the gain of the mode configured at sample k-1 (eta one-hot) scaled by
     its pressure_scale; zero when that configuration is passive/locked/switching or older
     than ``config_timeout_s``;
   - ``full_active``: the soft blend K = sum_i eta_i K_i with eta the MEM ratios of sample
     k-1 over the four control modes (``control_mode_ratios``, then masked to the modes
     with a gain and renormalised, as the node), zero when they are older than
     ``eta_timeout_s``; with ``use_supervisor`` (default true) also scaled by the
     pressure_scale of the configuration of sample k-1 and zero while it is switching or
     older than ``config_timeout_s``; ``use_supervisor: false`` (Ch 5: no valves) ignores it.
     Saturation at the gains file's ``u_max`` (4,) N before the scale;

   sample 0 has no sample k-1: its command is disabled (the node uses whatever arrived
   first, so the ROS run's command 0 is not deterministic; it is zero at rest);
5. plant: configuration k and command k into the ``ActuatorModel``
   (:mod:`his_ros.actuation`), ``f = forces(t_k, s_dot_k)`` held over the step to k+1
   (``s_dot_k`` the strut rates of state k: the flow-limited servo, as the node; for
   ``full_active`` the ideal force actuators, ``f`` = the command's forces).

Used by tests/integration/test_closed_loop.py and test_closed_loop_full_active.py (the ROS
run must equal it) and by ``his demo`` (the passive reference run with ``actuation=False``).
The NN eta source (``eta_source: nn``) is not covered (NotImplementedError).
"""

import numpy as np

from his.control.gains import CONTROL_MODES, full_state, load_gains, state_feedback, state_indices
from his.control.supervisor import (
    CONFIGS,
    SupervisorParams,
    ValveSupervisor,
    control_mode_ratios,
)
from his.mem import MotionModeEnergy
from his.models import build_model
from his.params import load_vehicle
from his.scenarios import load_scenario

SUPERVISOR_KEYS = ('dwell_time_s', 'ratio_hysteresis', 'min_ratio', 'release_fraction',
                   'ramp_down_s', 'switch_time_s', 'ramp_up_s', 'input_timeout_s',
                   'heartbeat_timeout_s', 'pressure_limit_pa', 'recovery_time_s',
                   'failsafe_config')


def _stamp_s(t):
    """A time (s) through a ROS stamp (ns integer, then sec + nanosec * 1e-9), as the nodes."""
    ns = round(t * 1e9)
    return ns // 10 ** 9 + (ns % 10 ** 9) * 1e-9


def _shipped_gains(arch, vehicle):
    from pathlib import Path

    import his
    return (Path(his.__file__).parent / 'data' / 'control'
            / f'gains_{arch}_{Path(vehicle).stem}.npz')


def closed_loop(cfg, duration=None, actuation=None, scenario=None):
    """Run the closed loop of a closed_loop.yaml parameter mapping offline.

    Parameters
    ----------
    cfg : dict
        The parsed parameter file (``{node: {'ros__parameters': {...}}}``) with blocks
        ``plant``, ``mem``, ``supervisor`` and ``controller``; nested keys as in YAML.
    duration : float, optional
        Simulated time (s); default ``plant.duration_s``.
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
    from his_ros.actuation import ActuatorModel

    from his_plant_node.plants import build_plant

    def block(name):
        return cfg.get(name, {}).get('ros__parameters', {})
    pp, mp, sp, cp = block('plant'), block('mem'), block('supervisor'), block('controller')
    act_cfg = pp.get('actuation', {})
    enabled = act_cfg.get('enabled', False) if actuation is None else bool(actuation)
    dt = float(pp.get('dt_s', 0.001))
    duration = float(pp.get('duration_s', 4.0) if duration is None else duration)
    vehicle = load_vehicle(pp.get('vehicle', 'suv_table3_2'))
    sc = load_scenario(scenario or pp['scenario'])
    plant, _ = build_plant(vehicle, '10dof', sc, {}, dt, None, duration,
                           pp.get('suspension', 'spring_damper'),
                           pp.get('his_working_pressure_pa', 20e5))
    mem = MotionModeEnergy(build_model(load_vehicle(mp.get('vehicle', 'suv_table3_2'))),
                           alpha=mp.get('alpha_J', 20.0), beta=mp.get('beta_J', 1000.0))
    alpha = float(mp.get('alpha_J', 20.0))
    params = SupervisorParams(**{k: sp[k] for k in SUPERVISOR_KEYS if k in sp},
                              required_heartbeats=())
    arch = cp.get('architecture', 'active_his')
    if arch not in ('active_his', 'full_active'):
        raise ValueError(f'controller architecture {arch!r}; expected active_his or full_active')
    if arch == 'full_active' and cp.get('eta_source', 'mem') != 'mem':
        raise NotImplementedError('the offline loop covers eta_source mem only')
    if act_cfg.get('architecture', 'active_his') != arch and enabled:
        raise ValueError(f"plant actuation.architecture {act_cfg.get('architecture')!r} "
                         f'differs from the controller architecture {arch!r}')
    use_sup = arch == 'active_his' or bool(cp.get('use_supervisor', True))
    eta_timeout = float(cp.get('eta_timeout_s', 0.05))
    gfile = cp.get('gains_file', 'shipped')
    gains = load_gains(_shipped_gains(arch, cp.get('vehicle', 'suv_table3_2'))
                       if gfile == 'shipped' else gfile)
    index = state_indices(gains)
    has_gain = np.array([m in gains.K for m in CONTROL_MODES])
    timeout = float(cp.get('config_timeout_s', 0.05))
    act = ActuatorModel(act_cfg.get('architecture', 'active_his'),
                        act_cfg.get('hydraulics', 'auto'), act_cfg.get('timeout_s', 0.05),
                        flow_limited=act_cfg.get('flow_limited', True))
    n = int(round(duration / dt)) + 1
    rows = {k: [] for k in ('t', 'q', 'q_dot', 'z_g', 'fz', 'pressure', 'enabled', 'config',
                            'pressure_scale', 'f_servo', 'dp', 'ratio', 'energy',
                            'circuit_pressure', 'force', 'eta', 'saturated')}
    sup, prev = None, None          # prev: (stamp s, config, switching, scale) of sample k-1
    eta_prev = None                 # (stamp s, eta (4,)) of the MEM sample k-1 (full_active)
    s = plant.sample()
    for k in range(n):
        t = _stamp_s(s.t)
        ms = mem.compute_one(np.r_[s.q7, s.q7_dot], s.z_g)
        if sup is None:
            sup = ValveSupervisor(params, t0=t)
        sup.on_mode_energy(t, ms.ratio, ms.energy, alpha)
        sup.on_controller_status(t, '')
        out = sup.update(max(t, sup.time))
        u, force, on, sat = 0.0, np.zeros(4), False, False
        eta = np.zeros(len(CONTROL_MODES))
        x = full_state(s.q7, s.q7_dot, s.z_g, s.z_g_dot)[index]
        if arch == 'active_his':
            if k > 0 and prev is not None and t - prev[0] <= timeout and not prev[2] \
                    and prev[1] in CONTROL_MODES and 0 <= prev[3] <= 1:
                eta = np.array([m == prev[1] for m in CONTROL_MODES], dtype=float)
                uu, sat = state_feedback(gains, x, eta, prev[3])
                u, on = float(uu[0]), True
        elif k > 0:
            scale, ok = 1.0, True
            if use_sup:       # the node: stale or switching configuration disables
                ok = prev is not None and t - prev[0] <= timeout and not prev[2]
                scale = prev[3] if ok else 1.0
            if ok and eta_prev is not None and t - eta_prev[0] <= eta_timeout \
                    and np.isfinite(scale) and 0 <= scale <= 1:
                e = eta_prev[1] * has_gain
                eta = e / e.sum() if e.sum() > 0 else e
                force, sat = state_feedback(gains, x, eta, scale)
                on = True
        prev = (t, out.config, bool(out.switching), float(out.pressure_scale))
        if np.isfinite(ms.ratio).all():       # the node drops non-finite ratios
            eta_prev = (t, control_mode_ratios(ms.ratio))
        # what the plant publishes with sample k: passive HIS circuits now, dp of the last step
        base = plant.circuit_pressures()
        pc = np.zeros(2) if base is None else np.asarray(base, float)
        if enabled:
            pc = pc + np.array([act.dp / 2, -act.dp / 2])
        f = np.zeros(4)
        if enabled:
            act.set_config(CONFIGS.index(out.config), t)
            act.set_command(t, k, on, u, force)
            f = act.forces(t, plant.strut_rates())   # flow-limited servo, as the node
        for key, val in (('t', s.t), ('q', s.q7), ('q_dot', s.q7_dot), ('z_g', s.z_g),
                         ('fz', s.fz), ('pressure', u), ('enabled', on),
                         ('config', CONFIGS.index(out.config)),
                         ('pressure_scale', out.pressure_scale), ('f_servo', f),
                         ('dp', act.dp if enabled else 0.0), ('ratio', ms.ratio),
                         ('energy', ms.energy), ('circuit_pressure', pc),
                         ('force', force), ('eta', eta), ('saturated', bool(sat))):
            rows[key].append(np.array(val, copy=True))
        if k + 1 < n:
            s = plant.step(f_act=f if enabled else None)
    return {k: np.array(v) for k, v in rows.items()}
