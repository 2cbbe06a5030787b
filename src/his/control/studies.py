"""Closed-loop studies behind ``his reproduce control`` (thesis §7.3, §7.4.7, Ch 5).

Each study returns plain dicts of SI numbers; :mod:`his.reproduce.control` turns them
into thesis-versus-ours rows. Short durations are parameters so tests can run them fast.
"""

import time
from pathlib import Path

import numpy as np

from his.control.gains import (
    CONTROL_MODES,
    STATE_Q_QDOT,
    STATE_VOCABULARY,
    ControllerGains,
    state_feedback,
)
from his.control.supervisor import SupervisorParams, ValveSupervisor
from his.control.switched import (
    CONFIGURATIONS,
    U_REF,
    SwitchedDesign,
    SwitchedWeights,
    certify,
    design_switched,
    switched_lmis,
)
from his.errors import HisError
from his.hydraulics.coupling import CoupledLinearSim
from his.hydraulics.passive_his import HISParams, PassiveHIS, ReducedPassiveHIS
from his.hydraulics.pressure_unit import PressureLimits, SupplyBudget
from his.hydraulics.suspensions import ActiveHIS, AntiRollBar, FullActive, SpringDamperOnly
from his.hydraulics.valves import DirectionalValveSet, sign_pattern
from his.mem import MotionModeEnergy
from his.models import build_model
from his.params import load_vehicle
from his.params.vehicle import DEFAULT_VEHICLE
from his.scenarios import load_scenario
from his.sim.car10dof_sim import simulate
from his.sim.suspension import SuspensionCoupling
from his.yamlio import load_yaml

#: MEM mode index (his.mem.modes.MODE_NAMES) of each controlled mode, CONTROL_MODES order.
MEM_INDEX = (2, 1, 0, 6)   # body_bounce, body_pitch, body_roll, articulation


# ----------------------------------------------------------------------------- roads
class OppositeHalfSines:
    """Four-post roll input of Figure 7.34: left up, right down, half-sine of ``freq``."""

    def __init__(self, amp=0.02, freq=0.5, t0=0.5, n_wheels=2, cycles=0.5):
        self.amp, self.freq, self.t0, self.cycles = amp, freq, t0, cycles
        self.side = np.array([1.0, -1.0]) if n_wheels == 2 else np.array([1.0, -1, 1, -1])

    def __call__(self, t):
        tau = t - self.t0
        on = 0.0 <= tau <= self.cycles / self.freq
        w = 2 * np.pi * self.freq
        z = self.amp * np.sin(w * tau) if on else 0.0
        zd = self.amp * w * np.cos(w * tau) if on else 0.0
        return self.side * z, self.side * zd


class CornerSine:
    """Four-post sine ``z_i = A_i sin(2 pi f t)`` (eq 7.14), e.g. articulation [1, -1, -1, 1]."""

    def __init__(self, amps, freq):
        self.amps, self.w = np.asarray(amps, float), 2 * np.pi * freq

    def __call__(self, t):
        return self.amps * np.sin(self.w * t), self.amps * self.w * np.cos(self.w * t)


# ----------------------------------------------------------------------- controllers
class DiscreteLTI:
    """A continuous LTI controller discretised (ZOH) at the step, ``u = K(y)``, SISO."""

    def __init__(self, K, dt):
        import control
        kd = control.c2d(K, dt, 'zoh')
        self.A, self.B = np.asarray(kd.A), np.asarray(kd.B)[:, 0]
        self.C, self.D = np.asarray(kd.C)[0], float(np.asarray(kd.D)[0, 0])
        self.x = np.zeros(self.A.shape[0])

    def __call__(self, y):
        u = self.C @ self.x + self.D * y
        self.x = self.A @ self.x + self.B * y
        return float(u)


def four_post_roll(model, design, road, duration=5.0, dt=1e-3, axles=2, flow_limited=True):
    """Passive versus H-infinity active HIS on the roll-plane half car (§7.4.7).

    The servo runs eq 7.15 with the pressure limit and, with ``flow_limited``, the valve's
    rated flow for the load flow of ``axles`` axles (the full car's roll circuit moves both
    axles' cylinders) and the relief valve (:meth:`PressureControlUnit.derivatives_with_flow`).

    Returns
    -------
    dict
        ``phi_passive``, ``phi_active`` (N,), ``t``, ``dp`` (Pa), ``flow`` (m^3/s, valve
        flow to ``axles`` axles), ``power`` (W, ``dp * flow``, hydraulic power the valve
        delivers), ``peak_power``, ``mech_power`` (W, delivered to the cylinders' motion),
        ``supply`` (SupplyBudget check), ``dp_peak``, ``flow_peak``, ``flow_saturated``
        (fraction of samples at the rated flow).
    """
    passive = CoupledLinearSim(model, SpringDamperOnly(2), road, dt=dt).run(duration)
    his = ActiveHIS(n_corners=2, config='roll', flow_limited=flow_limited, flow_scale=axles)
    ctl = DiscreteLTI(design.K, dt)
    phi_i = model.body_dofs.index('phi')

    def controller(t, X, xh, meas):
        return ctl(X[phi_i])

    act = CoupledLinearSim(model, his, road, controller=controller, dt=dt).run(duration)
    dp = np.array([his.unit.output(x) for x in act.xh])
    flow = np.array([his.valve_flow(x, sd, u, t) for x, sd, u, t
                     in zip(act.xh, act.s_dot, act.u, act.t, strict=True)])
    power = dp * flow
    qmax = his.unit.limits.flow_max
    return {'t': act.t, 'phi_passive': passive.X[:, phi_i], 'phi_active': act.X[:, phi_i],
            'dp': dp, 'dp_peak': float(np.max(np.abs(dp))), 'flow': flow,
            'flow_peak': float(np.max(np.abs(flow))), 'power': power,
            'flow_saturated': float(np.mean(np.abs(flow) >= qmax * (1 - 1e-9))),
            'peak_power': float(np.max(np.abs(power))), 'mech_power': axles * act.power(),
            'supply': SupplyBudget().check(act.t, flow, dp)}


def reduction(passive, active):
    """Peak reduction (%) of ``|active|`` against ``|passive|``."""
    return 100.0 * (1 - np.max(np.abs(active)) / np.max(np.abs(passive)))


def signed_peak_reductions(passive, active):
    """Reductions (%) of the positive and the negative peak."""
    pos = 100.0 * (1 - max(np.max(active), 0.0) / np.max(passive))
    neg = 100.0 * (1 - min(np.min(active), 0.0) / np.min(passive))
    return pos, neg


# -------------------------------------------------------------- switched controller
class SwitchedController:
    """``u = -K(eta) x`` with eta from the MEM ratios of the four controlled modes (eq 5.1).

    For ``active_his`` (``his`` given) this is the plain comparison rule of
    ``bump_study(rule='argmax')``: the valves follow the largest eta (at most one switch per
    ``dwell`` s, no energy gate, no pressure ramp) and the blended gain acts in whatever the
    valves are; :class:`SupervisedController` is what the stack does.
    """

    def __init__(self, gains, mem, his=None, dwell=0.1):
        self.gains, self.mem, self.his, self.dwell = gains, mem, his, dwell
        self.eta = np.array([1.0, 0, 0, 0])
        self.t_switch = -np.inf
        self.configs = []

    def __call__(self, t, X, xh, meas, z_g=None):
        s = self.mem.compute_one(X, z_g)
        r = np.asarray(s.ratio)[list(MEM_INDEX)]
        if np.sum(r) > 1e-9 and np.all(np.isfinite(r)):
            self.eta = r / np.sum(r)
        u = -self.gains.blend(self.eta) @ X
        if self.his is not None:
            mode = CONTROL_MODES[int(np.argmax(self.eta))]
            if mode != self.his.valves.target and t - self.t_switch >= self.dwell:
                self.his.command(mode, t)
                self.t_switch = t
            self.configs.append(self.his.valves.target)
            return float(np.clip(u[0], -PressureLimits().dp_max, PressureLimits().dp_max))
        return u


class SupervisedController:
    """``active_his`` as the ROS stack runs it (hinf_controller_node + valve_supervisor_node).

    Each step: the MEM of the state (``compute_one``, with the road under the wheels) feeds
    :class:`~his.control.supervisor.ValveSupervisor` (dwell, hysteresis, Table 3.1 energy
    gate, pressure ramp-down / valve switch / ramp-up); the valves of ``his`` follow its
    commanded configuration; the command is the configured mode's gain alone (eta one-hot)
    times the pressure scale, saturated at the gains file's ``u_max``
    (:func:`~his.control.gains.state_feedback`), and zero while the valves switch or the
    circuit is passive. ``lockstep`` uses the supervisor output of the previous sample, as
    the lock-step stack does (command k: state k, CircuitConfig k-1).

    Attributes
    ----------
    configs, phases : list of str
        Commanded configuration and supervisor phase at each step.
    scales, flows : list of float
        Pressure scale applied and servo valve flow (m^3/s) at each step.
    peak_energy : ndarray, shape (4,)
        Largest MEM energy (J) of each control mode seen (the energy gate's input).
    supervisor : ValveSupervisor
        Its ``transitions`` list every change of configuration or phase.
    """

    def __init__(self, gains, mem, his, params=None, lockstep=True):
        self.gains, self.mem, self.his, self.lockstep = gains, mem, his, lockstep
        self.supervisor = ValveSupervisor(params or default_supervisor_params(), t0=0.0)
        self.out = None
        self.configs, self.scales, self.flows, self.phases = [], [], [], []
        self.peak_energy = np.zeros(len(CONTROL_MODES))   # J, per CONTROL_MODES

    def __call__(self, t, X, xh, meas, z_g=None):
        s = self.mem.compute_one(X, z_g)
        self.peak_energy = np.maximum(self.peak_energy, np.asarray(s.energy)[list(MEM_INDEX)])
        prev = self.out
        self.supervisor.on_mode_energy(t, s.ratio, s.energy, self.mem.alpha)
        self.supervisor.on_controller_status(t, '')
        self.out = self.supervisor.update(t)
        if self.out.config != self.his.valves.target:
            self.his.command(self.out.config, t)
        use = prev if self.lockstep else self.out
        self.configs.append(self.out.config)
        self.phases.append(self.out.phase)
        u = 0.0
        if not (use is None or use.switching or use.config not in CONTROL_MODES):
            eta = np.zeros(len(CONTROL_MODES))
            eta[CONTROL_MODES.index(use.config)] = 1.0
            u = float(state_feedback(self.gains, X, eta, use.pressure_scale)[0][0])
        self.scales.append(0.0 if u == 0.0 else use.pressure_scale)
        self.flows.append(self.his.valve_flow(xh, meas['s_dot'], u, t))
        return u


def default_supervisor_params(**overrides):
    """Supervisor tuning of the closed-loop stack (config/closed_loop.yaml ``supervisor``).

    Read from that file when it is there (one source of truth for the offline studies and
    the nodes); else :class:`SupervisorParams` defaults with the valve switching time of
    :class:`DirectionalValveSet` (40 ms) and the pressure limit ``dp_max``.
    """

    fields = set(SupervisorParams.__dataclass_fields__) - {'required_heartbeats'}
    vals = {'switch_time_s': 0.04, 'pressure_limit_pa': PressureLimits().dp_max}
    path = Path(__file__).resolve().parents[3] / 'config' / 'closed_loop.yaml'
    try:
        block = load_yaml(path)['supervisor']['ros__parameters']
        vals.update({k: v for k, v in block.items() if k in fields})
    except Exception:   # noqa: BLE001 - no (readable) stack config: the documented defaults
        pass
    vals.update(overrides)
    return SupervisorParams(**vals)


def bump_study(model, gains_by_arch, road, duration=2.5, dt=1e-3, keep=False,
               rule='supervisor', supervisor=None, flow_limited=True):
    """Ch 5 bump: passive versus switched control, peak metrics per architecture.

    Parameters
    ----------
    rule : {'supervisor', 'argmax'}
        Valve logic of ``active_his``: :class:`SupervisedController` (the ROS stack's), or
        the plain argmax of eta with a 0.1 s dwell and the blended gain
        (:class:`SwitchedController`, kept for comparison).
    supervisor : SupervisorParams, optional
        Default :func:`default_supervisor_params`.
    flow_limited : bool
        Servo valves at their rated flow (one for active_his, one per corner for
        full_active).

    Returns
    -------
    dict
        architecture ('passive', 'active_his', 'full_active') -> metrics ``heave_acc``
        (m/s^2), ``pitch_acc`` (rad/s^2), ``tyre_load`` (N), ``deflection`` (m), ``energy``
        (J, positive work by the actuators), ``peak_power`` (W); active_his also
        ``configurations`` (those used) and ``transitions`` (supervisor events); with
        ``keep`` also the histories ``phi`` (N,), ``t``, ``heave`` (N,), ``power`` (N,) W
        and ``config``.
    """
    mem = MotionModeEnergy(model)
    out = {}
    kt = np.diag(model.K_t)
    n = model.n
    runs = {'passive': (SpringDamperOnly(4), None)}
    for arch, gains in gains_by_arch.items():
        if arch == 'active_his' and rule == 'supervisor':
            sp = supervisor or default_supervisor_params()
            # the valves take the supervisor's switching time, as the plant is configured
            valves = DirectionalValveSet('passive', switch_time=max(sp.switch_time_s, 1e-3))
            system = ActiveHIS(valves=valves, flow_limited=flow_limited)
            ctl = SupervisedController(gains, mem, system, sp)
        elif arch == 'active_his':
            system = ActiveHIS(config='bounce', flow_limited=flow_limited)
            ctl = SwitchedController(gains, mem, system)
        else:
            system, ctl = FullActive(flow_limited=flow_limited), SwitchedController(gains, mem)
        runs[arch] = (system, ctl)
    for arch, (system, ctl) in runs.items():
        wrapped = None
        if ctl is not None:
            def wrapped(t, X, xh, meas, ctl=ctl):
                return ctl(t, X, xh, meas, road(t)[0])
        tr = CoupledLinearSim(model, system, road, controller=wrapped, dt=dt).run(duration)
        acc = tr.X_dot[:, n:n + 3]
        tyre = kt * (tr.X[:, 3:n] - tr.z_g)
        p = tr.power()
        out[arch] = {'heave_acc': float(np.max(np.abs(acc[:, 0]))),
                     'pitch_acc': float(np.max(np.abs(acc[:, 1]))),
                     'tyre_load': float(np.max(np.abs(tyre))),
                     'deflection': float(np.max(np.abs(tr.s))),
                     'energy': float(np.sum(np.clip(p, 0, None)) * dt),
                     'peak_power': float(np.max(np.abs(p)))}
        if keep:
            out[arch].update(phi=tr.X[:, 2], t=tr.t, heave=acc[:, 0], pitch=acc[:, 1],
                             power=p)
        if ctl is not None and system.name == 'active_his':
            out[arch]['configurations'] = sorted(set(ctl.configs))
            if keep:
                out[arch]['config'] = list(ctl.configs)
                out[arch]['phase'] = list(getattr(ctl, 'phases', ctl.configs))
            if isinstance(ctl, SupervisedController):
                out[arch]['transitions'] = list(ctl.supervisor.transitions)
                out[arch]['flow_peak'] = float(np.max(np.abs(ctl.flows)))
                out[arch]['peak_mode_energy'] = dict(zip(CONTROL_MODES,
                                                         ctl.peak_energy.tolist(),
                                                         strict=True))
                out[arch]['alpha'] = mem.alpha
    return out


def deflection_bounded_design(vehicle, architecture='full_active', slack=1e-3,
                              solver='CLARABEL', weights=None):
    """Switched design with the suspension-deflection bound considered (thesis Ch 5).

    The thesis attributes "less or similar suspension deflections" to "the constraint on the
    suspension deflection limitation [being] considered in the controller design process".
    The shipped design (:func:`his.control.switched.design_switched`) minimises the sum of
    the modes' H-infinity bounds ``g_i`` only; bounce, pitch and roll sit at one floor, so
    many gains reach the optimum and the deflections are left to chance. This adds the
    deflection bound as the second stage of a lexicographic design, on the same LMIs
    (bounded-real lemma, common ``Y = P^-1``, pole disc, and for active_his the
    cross-configuration and passive stability LMIs):

    1. ``g_i*`` = the optimum of :func:`~his.control.switched.design_switched`;
    2. minimise ``t`` subject to all stage-1 LMIs with ``g_i <= (1 + slack) g_i*`` and
       ``C_s,j Y C_s,j^T <= t`` for the four strut deflections ``s_j = C_s,j x``.

    With ``V = x^T P x`` the bounded-real LMI gives ``V(x(T)) < g_i ||w||_2^2`` from rest,
    so ``|s_j(T)|^2 <= g_i ||w||_2^2 C_s,j Y C_s,j^T`` for every road of finite energy and
    every switching of eta: ``t`` is the energy-to-peak (generalised H2) bound of the
    deflections, the standard LMI form of a deflection constraint in constrained
    H-infinity suspension design. ``slack`` is a numerical tolerance on the optimum (the
    bump metrics change < 0.3 % between 1e-4 and 1e-2), not a trade-off weight.

    Returns
    -------
    gains : ControllerGains
        As :func:`his.control.design.design_gains` builds them (``u = -K x``, ``u_max``).
    info : dict
        ``gamma`` (mode -> g_i), ``gamma_opt`` (stage 1), ``bound`` and ``bound_opt``
        (max_j C_s,j Y C_s,j^T, m^2 per unit of ``g ||w||^2`` with the road w in units of
        ``road_ref``; stage 2 and the stage-1 optimum), ``K_opt`` (mode -> stage-1 gain,
        gains-file sign ``u = -K x``), ``certificate``
        (:func:`his.control.switched.certify`), ``solve_time`` (s, both stages).
    """

    import cvxpy as cp

    model = build_model(vehicle)
    area = ActiveHIS().area
    w = weights or SwitchedWeights()
    if w.u_ref is None:
        w = SwitchedWeights(**{**w.__dict__, 'u_ref': U_REF[architecture]})
    t0 = time.perf_counter()
    first = design_switched(model, architecture, area=area, weights=w, solver=solver)
    lm = switched_lmis(model, architecture, area, w)          # the stage-1 LMIs, again
    A, B, Bw, u_scale = lm.A, lm.B, lm.Bw, lm.u_scale
    Y, W, g = lm.Y, lm.W, lm.g
    bound = cp.Variable()
    cons = lm.constraints + [g[mode] <= (1 + slack) * first.gamma[mode]
                             for mode in CONFIGURATIONS]
    n, nb = model.n, model.n_body
    Cs = np.zeros((4, 2 * n))
    Cs[:, :nb], Cs[:, nb:n] = model.L.T, -np.eye(4)
    cons += [Cs[j] @ Y @ Cs[j] <= bound for j in range(4)]
    prob = cp.Problem(cp.Minimize(bound), cons)
    prob.solve(solver=getattr(cp, solver))
    if prob.status not in ('optimal', 'optimal_inaccurate') or Y.value is None:
        raise HisError(f'deflection-bounded design: stage 2 {prob.status}')
    Yv = 0.5 * (Y.value + Y.value.T)
    P = np.linalg.inv(Yv)
    P = 0.5 * (P + P.T)
    K = {mode: (W[mode].value @ P) * u_scale for mode in CONFIGURATIONS}
    design = SwitchedDesign(architecture=architecture, K=K, P=P,
                            gamma={mode: float(g[mode].value) for mode in CONFIGURATIONS},
                            A=A, B=B, Bw=Bw, solver=solver,
                            solve_time=time.perf_counter() - t0, u_scale=u_scale, weights=w)
    cert = certify(design)
    Y1 = np.linalg.inv(first.P)
    limits = PressureLimits()
    u_max = [limits.dp_max] if architecture == 'active_his' else [limits.dp_max * area] * 4
    gains = ControllerGains(
        architecture=architecture, K={mo: -k for mo, k in K.items()},
        state_names=STATE_Q_QDOT, state_units=tuple(STATE_VOCABULARY[s] for s in STATE_Q_QDOT),
        gamma=design.gamma, vehicle_name=vehicle.name, vehicle_digest=vehicle.digest(),
        P=P, u_max=np.array(u_max), created={'by': 'his.control.studies'},
        info={'method': 'common-Lyapunov H-infinity state feedback, then the least '
                        'energy-to-peak deflection bound within (1 + slack) of each gamma',
              'slack': slack, 'certificate': cert})
    return gains, {'gamma': design.gamma, 'gamma_opt': dict(first.gamma),
                   'K_opt': {mo: -k for mo, k in first.K.items()},
                   'bound': float(bound.value),
                   'bound_opt': float(max(Cs[j] @ Y1 @ Cs[j] for j in range(4))),
                   'certificate': cert, 'solve_time': design.solve_time}


def fixed_mode_run(model, gains, road, mode, duration=2.5, dt=1e-3, flow_limited=False):
    """active_his with the valves held in ``mode`` and that mode's gain alone (diagnosis).

    Returns
    -------
    dict
        ``heave_acc`` (m/s^2) and ``pitch_acc`` (rad/s^2) peaks.
    """
    eta = np.zeros(len(CONTROL_MODES))
    eta[CONTROL_MODES.index(mode)] = 1.0
    his = ActiveHIS(config=mode, flow_limited=flow_limited)

    def ctl(t, X, xh, meas):
        return float(state_feedback(gains, X, eta)[0][0])
    tr = CoupledLinearSim(model, his, road, controller=ctl, dt=dt).run(duration)
    n = model.n
    return {'heave_acc': float(np.max(np.abs(tr.X_dot[:, n]))),
            'pitch_acc': float(np.max(np.abs(tr.X_dot[:, n + 1])))}


# ---------------------------------------------------------------- passive systems
def passive_systems(working_pressure=20e5, reduced=False):
    """The three §7.3 cars' suspension systems: spring-damper, anti-roll bar, passive HIS.

    ``reduced`` picks :class:`ReducedPassiveHIS` (for the 10-DOF car's held-force hook).
    """
    cls = ReducedPassiveHIS if reduced else PassiveHIS
    return {'spring_damper': SpringDamperOnly(4), 'anti_roll_bar': AntiRollBar(),
            'his': cls(HISParams(working_pressure=working_pressure))}


def articulation_study(model, duration=4.0, dt=1e-3, amp=0.015, freq=1.0):
    """§7.3.7: 1 Hz articulation (eq 7.14, Amp_1 = -Amp_2 = -Amp_3 = Amp_4 = 0.015 m).

    Returns
    -------
    dict
        system -> steady-state amplitudes (last cycle) of the FL and RR deflections (m) and
        of the roll and pitch rates (rad/s).
    """
    road = CornerSine(amp * np.array([1.0, -1.0, -1.0, 1.0]), freq)
    out = {}
    last = int(round(1.0 / freq / dt))
    for name, system in passive_systems().items():
        tr = CoupledLinearSim(model, system, road, dt=dt).run(duration)
        n = model.n
        out[name] = {'defl_fl': float(np.ptp(tr.s[-last:, 0]) / 2),
                     'defl_rr': float(np.ptp(tr.s[-last:, 3]) / 2),
                     'roll_rate': float(np.ptp(tr.X[-last:, n + 2]) / 2),
                     'pitch_rate': float(np.ptp(tr.X[-last:, n + 1]) / 2)}
    return out


def manoeuvre_study(scenario, duration=None, dt=1e-3, vehicle=DEFAULT_VEHICLE,
                    working_pressure=40e5):
    """§7.3.5-7.3.6: peak roll of the three cars in a 10-DOF scenario (slalom, fishhook).

    Returns
    -------
    dict
        system -> ``peak_roll`` (rad); ``reduction_<system>`` (%) against the spring-damper
        car.
    """
    sc = load_scenario(scenario)
    vp = load_vehicle(vehicle)
    model = build_model(vp)
    out = {}
    for name, system in passive_systems(working_pressure, reduced=True).items():
        car, road, driver, speed, dur = sc.build(vp, dt, '10dof', duration)
        act = SuspensionCoupling(car, model, system, dt)
        tr = simulate(car, road, driver, speed, dur, dt=dt, actuator=act)
        out[name] = {'peak_roll': float(np.max(np.abs(tr.q7[:, 2])))}
    base = out['spring_damper']['peak_roll']
    for name in ('anti_roll_bar', 'his'):
        out[f'reduction_{name}'] = 100.0 * (1 - out[name]['peak_roll'] / base)
    return out


def mode_input_pattern(mode):
    """Sign pattern of a configuration (re-exported for reports)."""
    return sign_pattern(mode)
