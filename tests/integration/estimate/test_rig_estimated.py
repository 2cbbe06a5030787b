"""The detection and control chain on a rig's sensors alone (issue 15, item 4): real node
processes over DDS, stacks/rig_estimated.yaml.

The fake rig (his.rig.fake_rig: the rig's controller and a 7-DOF car on its posts) and
rig_bridge_node talk over the authenticated UDP link; the bridge's excitation drives the
posts in a 10 mm, 1.5 Hz roll sine; the estimator reads the bridge's SuspensionMeasurement
and the applied post positions (the road input), and mem, nn, supervisor and controller run
on its VehicleState; the ServoCommand and CircuitConfig go back to the rig through the
bridge. Real time on the wall clock at 200 Hz, so only what holds on a loaded machine is
asserted (how many samples each node keeps up with is issue 14's budget):

- every node exits 0; nobody meets a peer with an incompatible QoS (once, the bridge's
  reliable servo and valve readers matched no best-effort writer of a real-time stack, so
  no command reached the rig, and the estimator's reliable post reader never got a post);
- the measurements carry strictly increasing sample stamps (once, frames a late bridge
  cycle drained together shared one stamp and the estimator dropped them as stale);
- the estimated states are ``model_id: estimate``, in order, and the MEM on them finds the
  roll the rig applies: the roll modes dominant above alpha, body roll most often;
- the supervisor switches to the roll circuit and the controller's pressure reaches the
  rig: the bridge applied a servo set-point other than its base pressure.
"""

import collections

import numpy as np
import pytest
from rigutil import free_udp_ports, rig_key_file
from stackutil import REPO, read_bag, run_his

STACK = REPO / 'stacks' / 'rig_estimated.yaml'
BODY_ROLL, WHEEL_ROLL = 0, 4                 # ModeEnergy constants
ROLL, ACTIVE = 3, 4                          # CircuitConfig ROLL, PHASE_ACTIVE
ALPHA_J = 20.0                               # config/rig_estimated.yaml mem.alpha_J
BASE_PA = 2.0e6                              # rig_bridge.servo.base_pressure_pa


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.fixture(scope='module')
def run(ros_env, tmp_path_factory):
    tmp = tmp_path_factory.mktemp('rig_estimated')
    rig_port, bridge_port = free_udp_ports(2)
    key = rig_key_file()
    sets = [f'fake_rig.key_file={key}', f'rig_bridge.udp.key_file={key}',
            f'fake_rig.listen=127.0.0.1:{rig_port}', f'fake_rig.send_to=127.0.0.1:{bridge_port}',
            f'rig_bridge.udp.rig_port={rig_port}', f'rig_bridge.udp.local_port={bridge_port}',
            'fake_rig.duration=10.0', f'recorder.bag_path={tmp / "bag"}']
    args = ['launch', str(STACK)]
    for s in sets:
        args += ['--set', s]
    proc = run_his(args, ros_env, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-5000:]
    last = {}
    msgs = read_bag(tmp / 'bag')
    for arr in msgs['/diagnostics']:
        for st in arr.status:
            last[st.name] = {kv.key: kv.value for kv in st.values}
    return msgs, last, out


def test_every_node_exits_0_and_no_qos_mismatch(run):
    msgs, last, out = run
    for node in ('recorder', 'estimator', 'mem', 'nn', 'supervisor', 'controller',
                 'rig_bridge', 'fake_rig'):
        assert f'{node}: exit code 0' in out, node
    for name, values in last.items():
        assert int(values.get('qos_incompatible', 0)) == 0, (name, values)
    assert 'incompatible QoS' not in out


def test_measurements_carry_strictly_increasing_sample_stamps(run):
    meas = run[0]['/his/suspension_measurement']
    assert len(meas) > 100
    stamps = np.array([ns(m.header.stamp) for m in meas], dtype=np.int64)
    assert np.all(np.diff(stamps) > 0)
    assert np.all(np.diff([m.sample_index for m in meas]) > 0)


def test_estimated_states_find_the_roll_the_rig_applies(run):
    msgs, last, _ = run
    states = msgs['/his/vehicle_state']
    assert len(states) > 20 and {s.model_id for s in states} == {'estimate'}
    assert np.all(np.diff([s.sample_index for s in states]) > 0)
    assert np.all(np.diff([ns(s.header.stamp) for s in states]) > 0)
    assert int(last['/estimator']['published']) > 20
    # the posts are the road input (their reader matched: no QoS mismatch, above)
    assert 'post_position_4' in last['/estimator']['channels'].split(',')
    energetic = [m for m in msgs['/his/mode_energy'] if m.total_energy > ALPHA_J]
    assert len(energetic) > 10, len(msgs['/his/mode_energy'])
    # a roll pattern on the posts puts the energy in the roll modes, the body's most of all
    # (wheel roll takes a share when a starved estimator skips samples)
    dominant = collections.Counter(int(m.dominant_mode) for m in energetic)
    assert dominant[BODY_ROLL] + dominant[WHEEL_ROLL] >= 0.9 * len(energetic), dominant
    assert dominant.most_common(1)[0][0] == BODY_ROLL, dominant


def test_the_roll_circuit_is_switched_in_and_the_pressure_reaches_the_rig(run):
    msgs, _, _ = run
    configs = msgs['/his/circuit_config']
    assert any(c.config == ROLL and c.phase == ACTIVE for c in configs), \
        collections.Counter((c.config, c.phase) for c in configs)
    assert any(c.enabled for c in msgs['/his/servo_command'])
    # what the bridge sent while armed (a safe command carries the safe pressure instead)
    applied = np.array([m.servo_pressure for m in msgs['/his/rig/applied_command']
                        if m.bridge_state == 'active'])
    assert len(applied) > 100
    # base +/- dp/2 per circuit: only commanded pressures make it move (without any, the
    # bridge holds one value all run)
    assert np.ptp(applied[:, 0]) > 1e4 and np.ptp(applied[:, 1]) > 1e4, applied.min(0)
    # base + dp/2 and base - dp/2: both circuits pressurised, one above the other
    split = (applied > 0).all(axis=1) & (np.abs(applied[:, 0] - applied[:, 1]) > 1e3)
    assert split.any() and np.allclose(applied[split].sum(axis=1), 2 * BASE_PA)
