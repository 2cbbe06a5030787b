"""The offline closed loop (his.sim.closed_loop): the lock-step rules of the stack.

Reference: the lock-step order of docs/architecture.md (command k from state k and the
configuration / eta of sample k-1, applied over the step k -> k+1) and the active_his rule
of his.control.command (enabled only for a configured control mode that is not switching).
The equality with the ROS stack is tests/integration/closed_loop/.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

from his.control.gains import CONTROL_MODES
from his.control.supervisor import CONFIGS
from his.sim.closed_loop import SUPERVISOR_KEYS, closed_loop, stamp_s
from his.sim.plants import PLANT_DEFAULTS

REPO_CONFIG = Path(__file__).resolve().parents[3] / 'config'


@pytest.fixture(scope='module')
def runs():
    cfg = yaml.safe_load((REPO_CONFIG / 'closed_loop.yaml').read_text())
    return closed_loop(cfg, duration=0.8), closed_loop(cfg, duration=0.2, actuation=False)


def test_command_k_follows_the_configuration_of_sample_k_minus_1(runs):
    ref, _ = runs
    n = len(ref['t'])
    assert n == 801 and not ref['enabled'][0]                 # no sample -1: disabled
    control = {CONFIGS.index(m) for m in CONTROL_MODES}
    for k in np.flatnonzero(ref['enabled']):
        assert ref['config'][k - 1] in control
        one_hot = np.zeros(4)
        one_hot[CONTROL_MODES.index(CONFIGS[ref['config'][k - 1]])] = 1.0
        np.testing.assert_array_equal(ref['eta'][k], one_hot)
    assert ref['enabled'].sum() > 50          # the brake's pitch gets actuated within 0.8 s
    np.testing.assert_array_equal(ref['pressure'][~ref['enabled']], 0.0)


def test_passive_run_applies_no_servo_force(runs):
    _, passive = runs
    np.testing.assert_array_equal(passive['f_servo'], 0.0)
    np.testing.assert_array_equal(passive['dp'], 0.0)
    np.testing.assert_allclose(np.diff(passive['t']), PLANT_DEFAULTS['dt_s'], rtol=1e-9)


def test_stamp_goes_through_integer_nanoseconds():
    assert stamp_s(1.0005) == 1 + 500_000 * 1e-9
    assert stamp_s(0.001) == 0.001


def test_supervisor_keys_are_the_supervisor_parameters():
    assert 'required_heartbeats' not in SUPERVISOR_KEYS
    assert {'dwell_time_s', 'switch_time_s', 'failsafe_config'} <= set(SUPERVISOR_KEYS)
