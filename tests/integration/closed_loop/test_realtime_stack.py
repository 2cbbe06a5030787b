"""The plant's real-time (wall-clock) mode: start condition, closed loop end to end.

Real time is not deterministic (which best-effort samples a node drops, how late the plant
runs, depend on the load of the machine), so these tests assert only what holds on a loaded
2-core machine: the plant publishes nothing before its start condition holds, no node dies,
recorded sample indices strictly increase, the counters are on /diagnostics, the bag is
readable; never latency figures.

- ``realtime.start`` (his_plant_node/plant_node.py; default ``auto`` = ``wait`` for a bounded
  run): the plant waits for ``lockstep.min_subscribers`` on the state topic (and the
  ``lockstep.wait_topics``) as in lock-step, gives up after ``lockstep.start_timeout_s``.
- stacks/closed_loop_realtime.yaml (config/closed_loop_realtime.yaml): plant (10-DOF,
  actuation enabled) in one process; mem_node, valve_supervisor_node, hinf_controller_node
  and the recorder in the control container (his_ros.container); all with ``qos: sensor``,
  2 s on the wall clock.
- his.hydraulics.actuator.ActuatorModel: a command older than ``timeout_s`` is counted ``stale``
  and commands zero (ideal actuator: zero force at once; eq 7.15 servo: the load pressure
  decays to zero with the servo's 68 Hz dynamics).
"""

import subprocess
import time

import numpy as np
import pytest
from peercheck import check_bag
from stackutil import (
    REPO,
    cpu_hog,
    launch_and_read,
    realtime_scheduling_available,
    start_node,
    stop_node,
)

STACK = REPO / 'stacks' / 'closed_loop_realtime.yaml'
DURATION_S = 2.0
DT_S = 0.001
N = int(round(DURATION_S / DT_S)) + 1
NODES = ('/plant', '/mem', '/supervisor', '/controller', '/recorder')


def _plant_values(arrays, name):
    """Key -> value of the last DiagnosticStatus whose name contains ``name`` (or {})."""
    out = {}
    for arr in arrays:
        for st in arr.status:
            if name in st.name:
                out = {v.key: v.value for v in st.values}
                out['_level'] = st.level
    return out


def test_realtime_plant_waits_for_its_subscriber(in_domain, tmp_path):
    """A bounded real-time run publishes sample 0 only once the state topic has a
    subscriber: a reader that appears after the run's whole duration still gets it all."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from his_msgs.msg import RunStatus, VehicleState
    from his_ros import qos

    plant = start_node(['plant_node', '--ros-args', '-r', '__node:=rt_plant',
                        '-p', 'timing:=realtime', '-p', f'duration_s:={DURATION_S}',
                        '-p', 'lockstep.min_subscribers:=1', '-p', 'lockstep.start_delay_s:=0.3'],
                       in_domain, tmp_path / 'plant.log')
    rclpy.init()
    node = rclpy.create_node('rt_probe')
    status, diag, states = [], [], []
    try:
        node.create_subscription(RunStatus, '/his/run_status', status.append, qos.STATUS)
        node.create_subscription(DiagnosticArray, '/diagnostics', diag.append, 50)
        end = time.monotonic() + 60
        while not status and time.monotonic() < end and plant.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert status and status[-1].state == RunStatus.STARTING, plant.log.read_text()
        # longer than the run itself: an immediate start would have finished by now
        hold = time.monotonic() + DURATION_S + 0.5
        while time.monotonic() < hold:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert plant.poll() is None, plant.log.read_text()
        assert status[-1].state == RunStatus.STARTING
        assert all(int(_plant_values([a], 'rt_plant').get('published', 0)) == 0 for a in diag)
        node.create_subscription(VehicleState, '/his/vehicle_state', states.append, qos.SENSOR)
        end = time.monotonic() + 60
        while plant.poll() is None and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        for _ in range(20):                       # the final status and diagnostics
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    code, log = stop_node(plant)
    assert code == 0, log[-3000:]
    assert status[-1].state == RunStatus.FINISHED and status[-1].last_sample_index == N - 1
    idx = [m.sample_index for m in states]
    assert idx and np.all(np.diff(idx) > 0), 'sample indices must strictly increase'
    values = _plant_values(diag, 'rt_plant')
    assert int(values['published']) == N
    assert float(values['start_wait_s']) >= DURATION_S + 0.5     # waited for the reader
    assert int(values['overruns']) >= 0 and float(values['max_lag_s']) >= 0.0


def test_realtime_start_timeout_exits_1(ros_env, tmp_path):
    """No subscriber within lockstep.start_timeout_s: error on /diagnostics, exit code 1."""
    plant = start_node(['plant_node', '--ros-args', '-r', '__node:=rt_lonely',
                        '-p', 'timing:=realtime', '-p', 'duration_s:=1.0',
                        '-p', 'lockstep.start_timeout_s:=0.5'], ros_env, tmp_path / 'p.log')
    try:
        plant.wait(timeout=60)
    except subprocess.TimeoutExpired:
        pass                                         # stop_node reports it (code != 1)
    code, log = stop_node(plant)
    assert code == 1, log[-3000:]
    assert 'after start timeout' in log


@pytest.fixture(scope='module', params=['idle', 'cpu_hog'])
def rt_run(request, ros_env, tmp_path_factory):
    """(bag directory, (messages, launcher log)) of the stack, run on the machine as it is
    ('idle') and with a busy loop on every core ('cpu_hog', stackutil.cpu_hog): the nodes
    ask SCHED_FIFO, so the loop keeps its samples against normal-priority load; where
    SCHED_FIFO is refused the hog case is skipped, since the stack then needs the CPU share
    the hog takes. The checks are behaviour only (rt_bag), so both hold however late the
    plant runs (passed at load average 19 on the 2-core machine, issue 14)."""
    bag = tmp_path_factory.mktemp(f'realtime_{request.param}') / 'bag'
    if request.param == 'idle':
        # exit 0 = every node of the stack exited 0 (the launcher reports each exit code)
        return bag, launch_and_read(STACK, bag, ros_env, DURATION_S, timeout=300)
    ok, why = realtime_scheduling_available()
    if not ok:
        pytest.skip(why)
    with cpu_hog():
        return bag, launch_and_read(STACK, bag, ros_env, DURATION_S, timeout=300)


@pytest.fixture(scope='module')
def rt_bag(rt_run):
    """The run's (messages, log). The recorder reads /his/run_status, /diagnostics and
    /his/supervisor_transition with reliable readers (``reliable_topics`` in
    config/closed_loop_realtime.yaml), so the FINISHED status and the plant's last
    diagnostics are in the bag however many best-effort 1 kHz samples a starved recorder
    drops (issue 14: on a loaded 2-core machine it lost the end of the run). Every node must
    have exited 0 (launch_and_read asserts it)."""
    return rt_run[1]


def test_peers_read_the_realtime_bag(rt_run):
    # Foxglove's decoders, rosbags, mcap-ros2-support, rosbag2 Jazzy's metadata rules
    assert check_bag(rt_run[0]) == []


def test_realtime_closed_loop_runs_end_to_end(rt_bag):
    msgs, log = rt_bag
    # two processes: the plant, and the control container (mem, supervisor, controller,
    # recorder: stacks/closed_loop_realtime.yaml)
    for name in ('plant', 'control'):
        assert f'{name}: exit code 0' in log, name
    for topic in ('/his/vehicle_state', '/his/suspension_measurement', '/his/mode_energy',
                  '/his/servo_command', '/his/circuit_config'):
        idx = [m.sample_index for m in msgs.get(topic, [])]
        assert idx, (f'nothing recorded on {topic}; recorded counts '
                     f'{ {t: len(v) for t, v in msgs.items()} }; last diagnostics '
                     f'{ {n: _plant_values(msgs.get("/diagnostics", []), n) for n in NODES} }'
                     '\n' + log[-6000:])
        if topic == '/his/circuit_config':
            # the supervisor's wall-clock watchdog republishes the configuration with the
            # last sample index when the mode stream goes quiet; its sequence never repeats
            seq = [m.sequence for m in msgs[topic]]
            assert np.all(np.diff(seq) > 0), f'{topic}: sequence must strictly increase'
            assert np.all(np.diff(idx) >= 0), f'{topic}: sample indices must not go back'
        else:
            assert np.all(np.diff(idx) > 0), f'{topic}: sample indices must strictly increase'
        assert 0 <= idx[0] and idx[-1] <= N - 1
    status = msgs['/his/run_status']
    assert status[-1].state == 2 and status[-1].last_sample_index == N - 1     # FINISHED
    assert any(s.state == 1 for s in status)                                 # RUNNING seen


def test_realtime_run_drops_no_message_as_corrupt(rt_bag):
    """Nothing here is corrupt, so no node may count a drop as such (late and best-effort
    drops are other counters), and the controller's statuses are in the bag. In the
    control container the recorder gets them in process, serialised by rclpy without the
    trailing padding DDS adds, and its payload check once refused every one whose last
    string was shorter than 4 bytes (ControllerStatus, SupervisorTransition)."""
    msgs, _ = rt_bag
    for name in NODES:
        values = _plant_values(msgs['/diagnostics'], name)
        assert values, name
        assert int(values.get('dropped_corrupt', 0)) == 0, (name, values)
    assert msgs.get('/his/controller_status'), sorted(msgs)


def test_realtime_plant_counts_overruns_and_stale_commands(rt_bag):
    msgs, _ = rt_bag
    values = _plant_values(msgs['/diagnostics'], 'plant')
    assert int(values['published']) == N                    # no sample skipped
    assert float(values['start_wait_s']) > 0.5              # waited for the other nodes
    for key in ('overruns', 'actuation_stale', 'actuation_disabled', 'actuation_rejected'):
        assert int(values[key]) >= 0, key
    assert int(values['actuation_rejected']) == 0
    # the loop measured where it ends (his_ros.actuation): arrival at the plant after the
    # due time of the sample the command / configuration came from, never before it
    for path in ('servo_loop', 'mode_path'):
        p50, p99 = float(values[f'{path}_p50_us']), float(values[f'{path}_p99_us'])
        assert 0 < p50 <= p99 < 60e6, (path, p50, p99)             # us
    assert values['_level'] != 2, values                    # not ERROR (WARN on overruns)


def test_realtime_nodes_report_their_scheduling(rt_bag):
    """config/closed_loop_realtime.yaml asks SCHED_FIFO (sched_priority) of every node and a
    0 us PM QoS latency (cpu_dma_latency_us) of the loop nodes: each reports on /diagnostics
    what it got, the setting or the refusal (his_ros.runner). The recorder asks 40 but
    shares the control container with the loop nodes: one process runs at the highest
    priority its nodes ask (his_ros.runner.place_process)."""
    msgs, _ = rt_bag
    for name, prio in (('plant', 50), ('mem', 50), ('supervisor', 50), ('controller', 50),
                       ('recorder', 50)):
        got = _plant_values(msgs['/diagnostics'], f'/{name}').get('scheduling', '')
        assert got == f'SCHED_FIFO {prio}' or got.startswith(
            f'normal (SCHED_FIFO {prio} refused'), (name, got)
        qos = _plant_values(msgs['/diagnostics'], f'/{name}').get('cpu_dma_latency')
        if name == 'recorder':                  # not a loop node: no PM QoS request
            assert qos is None, qos
        else:                                   # held, or the refusal (his_ros.runner)
            assert qos == '0 us' or qos.startswith('none (/dev/cpu_dma_latency: '), (name, qos)
