"""The switched controller's command rule (his.control.command.SwitchedCommand).

Reference: eq 5.1 ``u = scale * sat(-(sum_i eta_i K_i) x)`` as :func:`state_feedback` computes
it (tests/unit/control/test_gains.py checks that against the gains file), the gating rules of
docs/controller-nodes.md (stale / switching / passive configuration, stale eta) and the
lock-step pick of the sample k-1 inputs.
"""

import copy

import numpy as np
import pytest

from his.control.command import (
    DEFAULTS,
    ConfigInput,
    SwitchedCommand,
    eta_from_mem,
    eta_from_nn,
)
from his.control.gains import CONTROL_MODES, full_state, load_gains, shipped_gains_path
from his.control.gains import state_feedback as eq_5_1
from his.control.supervisor import CONFIGS, control_mode_ratios

ROLL, PASSIVE = CONFIGS.index('roll'), CONFIGS.index('passive')
T_NS = 2_000_000_000                       # state stamp 2 s


@pytest.fixture(scope='module')
def gains():
    return {a: load_gains(shipped_gains_path(a)) for a in ('active_his', 'full_active')}


def state(seed=0):
    rng = np.random.default_rng(seed)
    return (rng.normal(0, 0.01, 7), rng.normal(0, 0.1, 7), rng.normal(0, 0.01, 4),
            rng.normal(0, 0.1, 4))


def x_of(rule, s):
    return full_state(*s)[rule.index]


def test_active_his_uses_the_configured_mode_scaled(gains):
    rule = SwitchedCommand(gains['active_his'])
    s = state()
    u, sat, name, fault, eta = rule.command(T_NS, *s, ConfigInput(1.99, ROLL, False, 0.5), None)
    one_hot = np.array([m == 'roll' for m in CONTROL_MODES], float)
    ref, ref_sat = eq_5_1(gains['active_his'], x_of(rule, s), one_hot, 0.5)
    np.testing.assert_array_equal(u, ref)
    assert (sat, name, fault) == (ref_sat, 'roll', '') and np.array_equal(eta, one_hot)
    np.testing.assert_array_equal(rule.u_prev, ref)
    assert rule.cfg_used.config == ROLL and rule.eta_item_used is None


@pytest.mark.parametrize('cfg, fault', [
    (None, ''),                                              # no configuration yet
    (ConfigInput(2.0 - DEFAULTS.config_timeout_s - 1e-3, ROLL, False, 1.0), ''),   # stale
    (ConfigInput(1.999, ROLL, True, 1.0), ''),               # valves switching
    (ConfigInput(1.999, PASSIVE, False, 1.0), ''),           # passive circuit
    (ConfigInput(1.999, ROLL, False, 1.5), 'invalid pressure_scale 1.5'),
])
def test_active_his_is_disabled_without_a_usable_configuration(gains, cfg, fault):
    rule = SwitchedCommand(gains['active_his'])
    rule.u_prev = np.ones(1)
    u, sat, name, got, _ = rule.command(T_NS, *state(), cfg, None)
    assert u is None and not sat and got == fault
    assert name == ('roll' if fault else 'none')
    np.testing.assert_array_equal(rule.u_prev, [0.0])      # a disabled command is zero


@pytest.mark.parametrize('bad, fault', [(slice(0, 6), 'dropped_wrong_size'),
                                        (None, 'non-finite state sample')])
def test_malformed_state_is_refused_before_any_input_is_used(gains, bad, fault):
    rule = SwitchedCommand(gains['active_his'])
    q, qd, zg, zgd = state()
    if bad is None:
        qd[3] = np.nan
    else:
        q = q[bad]
    u, _, name, got, eta = rule.command(T_NS, q, qd, zg, zgd,
                                        ConfigInput(1.999, ROLL, False, 1.0), None)
    assert (u, name, got, eta) == (None, 'none', fault, None)
    assert rule.cfg_used is None and rule.t_prev is None      # nothing advanced


def test_full_active_blend_is_masked_and_renormalised(gains):
    g = copy.copy(gains['full_active'])
    object.__setattr__(g, 'K', {m: k for m, k in g.K.items() if m != 'roll'})   # no roll gain
    rule = SwitchedCommand(g, use_supervisor=False)
    eta_in = np.array([0.1, 0.2, 0.3, 0.4])
    s = state(1)
    u, _, name, fault, eta = rule.command(T_NS, *s, None, (1.999, eta_in))
    np.testing.assert_allclose(eta, [0.1 / 0.7, 0.2 / 0.7, 0.0, 0.4 / 0.7], rtol=1e-15)
    np.testing.assert_array_equal(u, eq_5_1(g, x_of(rule, s), eta, 1.0)[0])
    assert (name, fault) == ('blend', '')
    stale = (2.0 - DEFAULTS.eta_timeout_s - 1e-3, eta_in)
    assert rule.command(T_NS, *s, None, stale)[0] is None


def test_full_active_with_supervisor_takes_its_scale(gains):
    rule = SwitchedCommand(gains['full_active'], use_supervisor=True)
    s, eta = state(2), np.array([0.25, 0.25, 0.25, 0.25])
    u = rule.command(T_NS, *s, ConfigInput(1.999, ROLL, False, 0.3), (1.999, eta))[0]
    np.testing.assert_array_equal(u, eq_5_1(gains['full_active'], x_of(rule, s), eta, 0.3)[0])
    assert rule.command(T_NS, *s, ConfigInput(1.999, ROLL, True, 0.3), (1.999, eta))[0] is None


def test_lockstep_picks_the_inputs_of_sample_k_minus_1(gains):
    rule = SwitchedCommand(gains['full_active'])
    assert rule.inputs_for(0, lockstep=True) == (None, None, True)    # no sample -1
    assert rule.inputs_for(5, lockstep=True)[2] is False              # nothing arrived yet
    for k in (3, 4, 5):
        rule.add_config(k, ConfigInput(k * 1e-3, ROLL, False, 1.0))
        rule.add_eta(k, k * 1e-3, np.full(4, 0.25))
    cfg, eta, ready = rule.inputs_for(5, lockstep=True)
    assert ready and cfg.t == 4e-3 and eta[0] == 4e-3
    cfg, eta, ready = rule.inputs_for(5, lockstep=False)            # real time: the newest
    assert ready and cfg.t == 5e-3 and eta[0] == 5e-3
    rule.add_config(6, ConfigInput(6e-3, ROLL, False, 1.0))
    assert rule.inputs_for(7, lockstep=True)[2] is False             # eta of 6 missing


def test_history_is_bounded(gains):
    rule = SwitchedCommand(gains['active_his'], history=8)
    for k in range(100):
        rule.add_config(k, ConfigInput(k * 1e-3, ROLL, False, 1.0))
    assert len(rule.configs.by_index) == 8 and rule.configs.get(91) is None
    assert rule.configs.get(99).t == 99e-3


def test_eta_conversions_refuse_bad_ratios():
    r = np.array([0.1, 0.2, 0.3, 0.1, 0.1, 0.1, 0.1])
    np.testing.assert_array_equal(eta_from_mem(r), control_mode_ratios(r))
    assert eta_from_mem(np.r_[r[:6], np.nan]) is None and eta_from_mem(r[:6]) is None
    np.testing.assert_allclose(eta_from_nn(1.0, 2.0, 1.0), [0.25, 0.5, 0.25, 0.0])
    assert eta_from_nn(0.0, 0.0, 0.0) is None and eta_from_nn(np.nan, 1.0, 1.0) is None


def test_pressure_states_need_active_his(gains):
    from his.control.gains import GainsError
    g = copy.copy(gains['full_active'])
    object.__setattr__(g, 'state_names', tuple(g.state_names) + ('dp',))
    with pytest.raises(GainsError, match='dp/dp_dot'):
        SwitchedCommand(g)


def test_output_scale_and_timeouts_are_read_live_from_the_settings(gains):
    """The node passes its parameter dict: a run-time change applies from the next command
    (output_scale multiplies after saturation, eq 5.1's scale)."""
    settings = DEFAULTS.settings()
    rule = SwitchedCommand(gains['active_his'], settings=settings)
    s, cfg = state(3), ConfigInput(1.999, ROLL, False, 0.8)
    u1 = rule.command(T_NS, *s, cfg, None)[0]
    settings['output_scale'] = 0.25
    u2 = rule.command(T_NS, *s, cfg, None)[0]
    one_hot = np.array([m == 'roll' for m in CONTROL_MODES], float)
    np.testing.assert_array_equal(u2, eq_5_1(gains['active_his'], x_of(rule, s), one_hot,
                                             0.8 * 0.25)[0])
    assert not np.array_equal(u1, u2)
    settings['config_timeout_s'] = 1e-4                      # now the 1 ms old config is stale
    assert rule.command(T_NS, *s, cfg, None)[0] is None
    assert DEFAULTS.settings(output_scale=0.5, unrelated=1) == {
        'eta_timeout_s': 0.05, 'config_timeout_s': 0.05, 'output_scale': 0.5}
