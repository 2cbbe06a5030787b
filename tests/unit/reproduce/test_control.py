"""``his reproduce control`` rows and the ``his control`` command line."""

import numpy as np
import pytest

from his.cli import build_parser
from his.reproduce import control as rc

KEYS = {'finding', 'thesis', 'ours', 'difference', 'ok', 'note'}


def test_pressure_unit_rows_are_ok_and_well_formed():
    rows = rc.pressure_unit_rows()
    assert len(rows) == 3
    for r in rows:
        assert set(r) == KEYS and r['ok']


def test_passive_rows_report_table_7_5():
    rows = {r['finding']: r for r in rc.passive_rows()}
    k20 = rows['Table 7.5: k_tr of the 20-bar HIS (kN m/rad)']
    assert k20['thesis'] == 22.9 and k20['ok']
    assert abs(k20['ours'] - 22.9) < 0.3
    assert all(set(r) == KEYS for r in rows.values())


def test_articulation_rows_show_the_bar_stiffening_articulation():
    from his.models import build_model
    from his.params import load_vehicle
    rows = rc.articulation_rows(build_model(load_vehicle('suv_table3_2')), 2e-3)
    bar = next(r for r in rows if 'anti-roll bar vs' in r['finding'])
    assert bar['ours'] < 0 and bar['ok']
    his = next(r for r in rows if 'HIS vs spring-damper' in r['finding'])
    assert abs(his['ours']) < abs(bar['ours'])
    assert all(np.isfinite(r['ours']) for r in rows if isinstance(r['ours'], float))


def test_cli_registers_design_and_hinf():
    p = build_parser()
    args = p.parse_args(['control', 'design', '--arch', 'full_active', '--out', 'x.npz'])
    assert args.arch == 'full_active' and args.out == 'x.npz' and callable(args.func)
    args = p.parse_args(['control', 'hinf', '--json'])
    assert args.json
    with pytest.raises(SystemExit):
        p.parse_args(['control', 'design', '--arch', 'quarter_car'])


# ---- the offline closed loop runs the stack's supervisor (his.control.studies) ----------
class _StubMEM:
    """MEM stand-in: a scripted (ratio (7,), energy (7,)) per call; alpha 20 J."""

    alpha = 20.0

    def __init__(self, script):
        self.script = script

    def compute_one(self, X, z_g=None):
        from types import SimpleNamespace
        ratio, energy = self.script(self.t)
        return SimpleNamespace(ratio=np.asarray(ratio, float), energy=np.asarray(energy, float))


def _pitch_then_bounce(t):
    # MEM indices: 0 body_roll, 1 body_pitch, 2 body_bounce (his.mem.modes)
    r = np.zeros(7)
    if t < 0.1:
        return r, r                                   # nothing: VIBRATION
    r[1 if t < 0.8 else 2] = 1.0
    return r, 100.0 * r


def test_supervised_controller_follows_the_supervisor_like_the_stack():
    from his.control.design import default_gains_path
    from his.control.gains import load_gains, state_feedback
    from his.control.studies import SupervisedController, default_supervisor_params
    from his.hydraulics import ActiveHIS
    gains = load_gains(default_gains_path('active_his'))
    mem = _StubMEM(_pitch_then_bounce)
    his = ActiveHIS(config='passive')
    params = default_supervisor_params(dwell_time_s=0.5, ramp_down_s=0.02, switch_time_s=0.04,
                                       ramp_up_s=0.02)
    ctl = SupervisedController(gains, mem, his, params)
    X = np.linspace(-0.01, 0.01, 14)
    meas = {'s_dot': np.zeros(4)}
    us, dt = [], 1e-3
    for k in range(1500):
        mem.t = t = k * dt
        us.append(ctl(t, X, his.initial_state(), meas))
        assert his.valves.target == ctl.out.config             # valves follow the supervisor
    us, cfg = np.array(us), ctl.configs
    assert np.all(us[:100] == 0.0) and cfg[99] == 'passive'    # energy gate: passive
    # pitch: switching 40 ms (no command), ramp-up 20 ms, then the pitch gain alone
    t_on = 0.1 + 0.04 + 0.02 + 2 * dt
    k = int(round(t_on / dt)) + 5
    assert cfg[k] == 'pitch'
    eta = np.array([0.0, 1.0, 0.0, 0.0])
    assert us[k] == pytest.approx(state_feedback(gains, X, eta)[0][0])
    assert np.all(us[100:int(0.14 / dt)] == 0.0)
    # bounce takes over after the dwell, through ramp-down -> switching -> ramp-up
    phases = [(tr.to_config, tr.to_phase) for tr in ctl.supervisor.transitions]
    i = phases.index(('pitch', 'ramp_down'))
    assert phases[i + 1] == ('bounce', 'switching')
    assert us[-1] == pytest.approx(state_feedback(gains, X, np.array([1.0, 0, 0, 0]))[0][0])
    down = [tr.t for tr in ctl.supervisor.transitions if tr.to_phase == 'ramp_down'][0]
    assert down >= 0.8 and abs(us[int(round(down / dt)) + 12]) < abs(us[int(0.79 / dt)])


def test_supervisor_params_come_from_the_stack_config():
    from pathlib import Path

    import yaml

    from his.control.studies import default_supervisor_params
    path = Path(__file__).resolve().parents[3] / 'config' / 'closed_loop.yaml'
    if not path.exists():
        pytest.skip('no config/closed_loop.yaml in this checkout')
    block = yaml.safe_load(path.read_text())['supervisor']['ros__parameters']
    p = default_supervisor_params()
    for key in ('dwell_time_s', 'switch_time_s', 'ramp_down_s', 'min_ratio'):
        if key in block:
            assert getattr(p, key) == pytest.approx(float(block[key]))
    assert default_supervisor_params(dwell_time_s=0.1).dwell_time_s == 0.1


def test_four_post_loop_is_held_at_the_rated_valve_flow():
    from his.control.roll_hinf import design_roll_hinf
    from his.control.studies import OppositeHalfSines, four_post_roll
    from his.hydraulics import ActiveHIS
    from his.models import build_model
    from his.params import load_vehicle
    model = build_model(load_vehicle('roll_half_car_table4_1'))
    design = design_roll_hinf(model, ActiveHIS().area)
    road = OppositeHalfSines(cycles=1.0)
    lim = ActiveHIS().unit.limits
    res = four_post_roll(model, design, road, duration=2.0)
    free = four_post_roll(model, design, road, duration=2.0, flow_limited=False)
    assert free['flow_peak'] > lim.flow_max          # the ideal loop asks more than 40 L/min
    assert res['flow_peak'] <= lim.flow_max * (1 + 1e-9) and res['flow_saturated'] > 0
    # hydraulic power is dp * Q_valve; within the 1 kW motor and the supply not depleted
    np.testing.assert_allclose(res['power'], res['dp'] * res['flow'])
    assert res['peak_power'] <= 1000.0 and not res['supply']['depleted']


def test_bump_study_sequences_switches_through_a_pressure_ramp_down():
    # Ch 5 bump with the shipped gains: every change between two actuated modes goes
    # active -> ramp_down -> switching (no switch under pressure), and one servo stays
    # within its rated flow (docs/control.md)
    from his.control.design import default_gains_path
    from his.control.gains import CONTROL_MODES, load_gains
    from his.control.studies import bump_study
    from his.hydraulics.pressure_unit import PressureLimits
    from his.models import build_model
    from his.params import load_vehicle
    from his.road.profiles import BumpRoad
    vehicle = load_vehicle('suv_table3_2')
    model = build_model(vehicle)
    road = BumpRoad(model.wheel_x, model.wheel_y, height=0.05, width=3.0, speed=20 / 3.6,
                    start=0.5)
    gains = {'active_his': load_gains(default_gains_path('active_his'), vehicle)}
    r = bump_study(model, gains, road, duration=1.0, dt=2e-3)['active_his']
    trs = r['transitions']
    assert {'pitch', 'bounce'} <= set(r['configurations'])
    for prev, nxt in zip(trs, trs[1:], strict=False):
        if nxt.to_phase == 'switching' and prev.from_config in CONTROL_MODES:
            assert prev.to_phase == 'ramp_down' and nxt.from_phase == 'ramp_down'
    assert r['flow_peak'] <= PressureLimits().flow_max * (1 + 1e-9)
