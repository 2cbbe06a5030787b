"""The closed loop with its nodes in one process (his_ros.container, stack key ``container``).

- Lock-step: stacks/closed_loop.yaml with every node in one container equals the offline
  closed loop (:func:`his.sim.closed_loop.closed_loop`) to the same 1e-12 as the
  one-process-per-node run (test_closed_loop.py): in-process delivery changes the
  transport, not one operation of the loop.
- Peers outside the container: a reader in this test process gets the container's
  in-process topics over DDS (each writer hands a sample to DDS only while an outside
  reader is matched), and the nodes keep their own names on the graph.
- SIGINT stops every node of the container; the bag is closed and readable and its last
  RunStatus says how the run ended.
"""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from stackutil import REPO, launch_and_read, read_bag, start_node, stop_node

DURATION_S = 1.0
LOOP = ('plant', 'mem', 'supervisor', 'controller', 'recorder')


def composed(stack, tmp_path, name='loop'):
    """A copy of ``stack`` (a stacks/ file) with every node in container ``name``."""
    data = yaml.safe_load(stack.read_text())
    data['parameters'] = str((stack.parent / data['parameters']).resolve())
    for node in data['nodes']:
        node['container'] = name
    path = tmp_path / stack.name
    path.write_text(yaml.safe_dump(data))
    return path


def by_index(msgs, topic):
    return {m.sample_index: m for m in msgs[topic]}


def test_composed_lockstep_loop_equals_the_offline_closed_loop(ros_env, tmp_path):
    from his.sim.closed_loop import closed_loop
    stack = composed(REPO / 'stacks' / 'closed_loop.yaml', tmp_path)
    msgs, log = launch_and_read(stack, tmp_path / 'bag', ros_env, DURATION_S, timeout=300)
    assert 'started loop (pid' in log and 'started plant' not in log    # one process
    cfg = yaml.safe_load((REPO / 'config' / 'closed_loop.yaml').read_text())
    ref = closed_loop(cfg, duration=DURATION_S)
    n = len(ref['t'])
    states = by_index(msgs, '/his/vehicle_state')
    cmds = by_index(msgs, '/his/servo_command')
    configs = by_index(msgs, '/his/circuit_config')
    for topic in ('/his/vehicle_state', '/his/servo_command', '/his/circuit_config',
                  '/his/mode_energy', '/his/suspension_measurement'):
        assert sorted(by_index(msgs, topic)) == list(range(n)), topic
    np.testing.assert_allclose([states[k].q for k in range(n)], ref['q'], rtol=0, atol=1e-12)
    np.testing.assert_allclose([states[k].q_dot for k in range(n)], ref['q_dot'], rtol=0,
                               atol=1e-10)
    np.testing.assert_allclose([cmds[k].pressure for k in range(1, n)], ref['pressure'][1:],
                               rtol=1e-12, atol=1e-6)                       # Pa
    assert [configs[k].config for k in range(n)] == list(ref['config'])
    assert ref['enabled'].sum() > 100          # the loop acted: a test that can fail
    assert msgs['/his/run_status'][-1].state == 2                           # FINISHED
    # every node still reports under its own name, with its share of the process's CPU
    names = {st.name for arr in msgs['/diagnostics'] for st in arr.status}
    for node in LOOP:
        assert f'/{node}' in names, names
    plant = [{v.key: v.value for v in st.values} for arr in msgs['/diagnostics']
             for st in arr.status if st.name == '/plant'][-1]
    assert plant['container'] == ','.join(LOOP)
    assert float(plant['container_cpu_s']) > 0


@pytest.fixture
def composed_realtime(in_domain, tmp_path):
    """The real-time stack with all five nodes in one process
    (stacks/closed_loop_realtime_composed.yaml), unbounded, plus a
    reader of two of its in-process topics in this process."""
    import rclpy
    from rclpy.node import Node

    from his_msgs.msg import ServoCommand, VehicleState
    from his_ros import qos
    bag = tmp_path / 'bag'
    proc = start_node([sys.executable, '-m', 'his.cli', 'launch',
                       str(REPO / 'stacks' / 'closed_loop_realtime_composed.yaml'),
                       '--set', 'plant.duration_s=0.0', '--set', f'recorder.bag_path={bag}',
                       '--set', 'plant.realtime.start=immediate'], in_domain,
                      tmp_path / 'launch.log')
    rclpy.init()
    node = Node('composed_peer')
    got = {'state': [], 'cmd': []}
    node.create_subscription(VehicleState, '/his/vehicle_state',
                             lambda m: got['state'].append(m.sample_index), qos.SENSOR)
    node.create_subscription(ServoCommand, '/his/servo_command',
                             lambda m: got['cmd'].append(m.sample_index), qos.SENSOR)
    try:
        yield proc, node, got, bag
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if proc.poll() is None:
            stop_node(proc)


def test_outside_reader_gets_in_process_topics_and_sigint_stops_all(composed_realtime):
    import rclpy
    proc, node, got, bag = composed_realtime
    end = time.monotonic() + 120
    while time.monotonic() < end and (len(got['state']) < 200 or len(got['cmd']) < 20):
        rclpy.spin_once(node, timeout_sec=0.05)
        assert proc.poll() is None, proc.log.read_text()[-3000:]
    assert len(got['state']) >= 200 and len(got['cmd']) >= 20, got
    assert np.all(np.diff(got['state']) > 0)                  # in order, no duplicates
    nodes = set(node.get_node_names())
    assert set(LOOP) <= nodes, nodes                          # five nodes, one process
    proc.send_signal(signal.SIGINT)
    code = proc.wait(timeout=120)
    log = proc.log.read_text()
    assert code == 0, log[-3000:]
    assert 'loop exited (exit code 0)' in log
    msgs = read_bag(bag)
    assert len(msgs['/his/vehicle_state']) > 100
    assert msgs['/his/run_status'][-1].state == 3             # ABORTED: stopped by SIGINT


@pytest.mark.parametrize('args, message', [
    ([], 'no --node given'),
    (['--node', 'nosuch_pkg/nosuch_exe'], "no executable 'nosuch_exe' in package"),
    (['--node', 'his_mem_node/mem_node', '--ros-args', '-r', '__node:=m', '-p', 'nosuch:=1'],
     "his_mem_node/mem_node: unknown parameter 'nosuch'"),
    (['--node', 'his_plant_node/plant_node', '--ros-args', '-r', '__node:=p1',
      '--node', 'his_plant_node/plant_node', '--ros-args', '-r', '__node:=p2'],
     "nodes ['p1', 'p2'] each drive their own loop"),
])
def test_container_refuses_bad_command_lines(ros_env, args, message):
    """Exit 2 with one line naming the problem, no traceback."""
    from his.launch.stack import resolve_executable
    proc = subprocess.run([str(resolve_executable('his_ros', 'container')), *args], env=ros_env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr and 'Traceback' not in proc.stderr, proc.stderr
