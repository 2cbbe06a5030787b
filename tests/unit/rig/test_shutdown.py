"""Shutting the bridge down while the rig moves: the commanded velocity must not step
(issue 13, item 2 and deliverable 1: "a hold is a limited ramp, never a step"); the
shutdown brakes within the limiter, then holds. In-memory rig, no clock."""

import numpy as np
import pytest
from memrig import MS, assert_within_limits, make_bridge, run, trajectory

from his.rig.frames import MODE_ACTIVE, MODE_SAFE, CommandFrame

DT = 0.002                       # a 500 Hz bridge


def _moving_bridge(mass=2000.0):
    """A bridge whose posts run at the 0.4 m/s limit (Table 6.2) towards +60 mm."""
    rig, br = make_bridge(dt=DT, mass=mass)
    t = run(br, 0, 5, int(DT * 1e9))
    cmd = CommandFrame(mode=MODE_ACTIVE)
    cmd.post_position = np.full(4, 0.06)
    br.set_command(cmd, t)
    t = run(br, t, 40, int(DT * 1e9))            # 80 ms: at 0.4 m/s, not yet there
    assert br.state == 'active'
    np.testing.assert_allclose(br.limiter.v[:4], 0.4)
    return rig, br, t


@pytest.mark.parametrize('mass', [2000.0, 3000.0, 500.0])
def test_shutdown_brakes_within_the_limits_then_holds(mass):
    rig, br, t = _moving_bridge(mass)
    waits = []
    sent = br.deactivate(t, wait=waits.append, hold_cycles=3)
    _, x, v, mode = trajectory(rig)
    # the whole command stream, through the shutdown: |x|, |v|, |dv/dt| within Table 6.2
    # (acceleration: min(20 g, 40 kN / (M/4) - g) per post), and x_k = x_k-1 + v_k dt
    assert_within_limits(br, x, v, DT)
    n_brake = len(sent) - 3
    # braking from 0.4 m/s at a_max takes ceil(0.4 / (a_max dt)) cycles
    a_post = br.limiter.a_max[0]
    assert n_brake == int(np.ceil(0.4 / (a_post * DT) - 1e-9)), (n_brake, a_post)
    assert all(c.mode == MODE_SAFE for c in sent)
    assert np.all(v[-3:] == 0.0) and np.all(x[-3:] == x[-1])    # then a hold
    assert np.all(mode[:-len(sent)] == MODE_ACTIVE)
    assert waits == [DT] * (len(sent) - 1)                      # one cycle apart


def test_shutdown_at_rest_is_only_the_hold():
    rig, br = make_bridge(dt=DT)
    run(br, 0, 5, int(DT * 1e9))
    sent = br.deactivate(10 * MS, hold_cycles=3)
    assert len(sent) == 3 and all(not np.any(c.velocity) for c in sent)
    np.testing.assert_array_equal(sent[0].position, br.limiter.x)
