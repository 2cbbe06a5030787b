"""Node parameters as a ROS 2 user meets them, on a real mem_node process over DDS.

- run time: a threshold set through the standard ``/<node>/set_parameters`` service
  (rcl_interfaces/srv/SetParameters) is range-checked, logged and used by the next sample
  (checked against the offline :class:`his.mem.MotionModeEnergy` with the new thresholds);
  an out-of-range value, a cross-check failure (beta_J <= alpha_J) and a read-only
  parameter are refused with a reason; the descriptors carry ranges and read-only flags;
- start-up: an integer for a double parameter is taken; a typo in a params file, a params
  file with a YAML syntax error and a malformed ``-p`` exit 2 with one line, no traceback.
"""

import math
import time

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from stackutil import STARTUP_S, spin_until, start_node, stop_node, vehicle_state

from his.mem import MotionModeEnergy
from his.models import build_model
from his.params import load_vehicle
from his_msgs.msg import ModeEnergy, VehicleState
from his_ros import qos
from his_ros.convert import state_arrays

NODE = 'mem_tune'


def _double(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))


def _call(node, client, request, timeout=STARTUP_S):
    assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not offered'
    future = client.call_async(request)
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    assert future.done(), f'{client.srv_name}: no answer'
    return future.result()


@pytest.fixture()
def mem_proc(in_domain, tmp_path):
    # alpha_J and beta_J given as integers: accepted for the double parameters
    proc = start_node(['mem_node', '--ros-args', '-r', f'__node:={NODE}', '-p', 'alpha_J:=20',
                       '-p', 'beta_J:=1000', '-p', 'max_age_s:=0.0'], in_domain,
                      tmp_path / 'mem.log')
    yield proc
    code, log = stop_node(proc)
    assert code == 0, log


def test_set_parameters_service_retunes_refuses_and_describes(mem_proc):
    rclpy.init()
    node = rclpy.create_node('param_tester')
    try:
        set_cli = node.create_client(SetParameters, f'/{NODE}/set_parameters')
        get_cli = node.create_client(GetParameters, f'/{NODE}/get_parameters')
        desc_cli = node.create_client(DescribeParameters, f'/{NODE}/describe_parameters')
        got = _call(node, get_cli, GetParameters.Request(names=['alpha_J', 'beta_J']))
        assert [(v.type, v.double_value) for v in got.values] == [
            (ParameterType.PARAMETER_DOUBLE, 20.0), (ParameterType.PARAMETER_DOUBLE, 1000.0)]

        desc = _call(node, desc_cli, DescribeParameters.Request(
            names=['alpha_J', 'beta_J', 'min_total_energy_J', 'vehicle', 'input_topic']))
        d = {x.name: x for x in desc.descriptors}
        for name in ('alpha_J', 'beta_J', 'min_total_energy_J'):
            assert not d[name].read_only and len(d[name].floating_point_range) == 1, name
            rng = d[name].floating_point_range[0]
            assert math.isfinite(rng.from_value) and math.isfinite(rng.to_value), name
        assert d['vehicle'].read_only and d['input_topic'].read_only

        pub = node.create_publisher(VehicleState, '/his/vehicle_state', qos.LOCKSTEP)
        out = {}
        node.create_subscription(ModeEnergy, '/his/mode_energy',
                                 lambda m: out.__setitem__(m.sample_index, m),
                                 qos.LOCKSTEP_READER)
        assert spin_until(node, lambda: pub.get_subscription_count() > 0, STARTUP_S)
        mem_model = build_model(load_vehicle('suv_table3_2'))

        def sample(index, alpha, beta):
            msg = vehicle_state(index, node.get_clock().now().nanoseconds,
                                np.random.default_rng(index))
            pub.publish(msg)
            assert spin_until(node, lambda: index in out, 60), f'no ModeEnergy {index}'
            X, zg = state_arrays(msg)
            ref = MotionModeEnergy(mem_model, alpha=alpha, beta=beta).compute_one(X, zg)
            got = out[index]
            assert (got.alpha, got.beta) == (alpha, beta)
            np.testing.assert_array_equal(np.asarray(got.mode_class), ref.mode_class)
            return np.asarray(got.mode_class), np.asarray(got.energy)

        classes0, energy = sample(0, 20.0, 1000.0)
        # thresholds placed between this state's mode energies, so the classes must change
        e = np.sort(energy)
        alpha, beta = float(e[2]), float(e[5])
        res = _call(node, set_cli, SetParameters.Request(
            parameters=[_double('alpha_J', alpha), _double('beta_J', beta)]))
        assert [r.successful for r in res.results] == [True, True], res.results
        classes1, _ = sample(1, alpha, beta)
        assert not np.array_equal(classes0, classes1)

        refused = {
            'out of range': _double('alpha_J', -1.0),
            'beta below alpha': _double('beta_J', alpha / 2),
            'read-only': Parameter(name='vehicle', value=ParameterValue(
                type=ParameterType.PARAMETER_STRING, string_value='ford_territory_table7_1')),
            'wrong type': Parameter(name='alpha_J', value=ParameterValue(
                type=ParameterType.PARAMETER_STRING, string_value='1.0')),
        }
        for case, prm in refused.items():
            res = _call(node, set_cli, SetParameters.Request(parameters=[prm]))
            assert not res.results[0].successful, case
            assert res.results[0].reason, case
        assert 'read-only' in _call(node, set_cli, SetParameters.Request(
            parameters=[refused['read-only']])).results[0].reason
        # an integer for a double is taken, as at start-up
        res = _call(node, set_cli, SetParameters.Request(parameters=[Parameter(
            name='min_total_energy_J', value=ParameterValue(
                type=ParameterType.PARAMETER_INTEGER, integer_value=0))]))
        assert res.results[0].successful, res.results[0].reason
        # the refused values left the node on the accepted thresholds
        sample(2, alpha, beta)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    code, log = stop_node(mem_proc)
    assert code == 0, log
    assert f'parameter alpha_J = {alpha!r} (was 20.0)' in log


BAD_STARTS = {
    'typo in params file': ('params', f'{NODE}:\n  ros__parameters:\n    alpah_J: 20.0\n',
                            "did you mean 'alpha_J'"),
    'YAML syntax error': ('params', f'{NODE}:\n  ros__parameters:\n    alpha_J: [20.0\n',
                          'line 4'),
    'mixed-type array': ('params', '/**:\n  ros__parameters:\n    x: [0, 0.5]\n', 'one type'),
    'doubled := of his launch': ('-p', 'alpha_J::=20.0', 'not a parameter name'),
    'unknown -p': ('-p', 'beta_j:=2000.0', "did you mean 'beta_J'"),
}


@pytest.mark.parametrize('case', sorted(BAD_STARTS))
def test_bad_configuration_exits_2_with_one_line(in_domain, tmp_path, case):
    kind, text, expected = BAD_STARTS[case]
    if kind == 'params':
        path = tmp_path / 'params.yaml'
        path.write_text(text)
        extra = ['--params-file', str(path)]
    else:
        extra = ['-p', text]
    proc = start_node(['mem_node', '--ros-args', '-r', f'__node:={NODE}', *extra], in_domain,
                      tmp_path / 'mem.log')
    try:
        proc.wait(timeout=120)
    finally:
        code, log = stop_node(proc)
    lines = [ln for ln in log.splitlines() if ln.strip()]
    assert code == 2, log
    assert 'Traceback' not in log and 'RCLError' not in log, log
    errors = [ln for ln in lines if ln.startswith(f'[{NODE}] error:')]
    assert len(errors) == 1 and expected in errors[0], log


def _in_process(node_class, args):
    from his_ros.runner import StopFlag
    rclpy.init(args=['test', '--ros-args', *args])
    return node_class(StopFlag())


def _set(node, name, value):
    from rclpy.parameter import Parameter as RclpyParameter
    return node.set_parameters([RclpyParameter(name, value=value)])[0]


def test_supervisor_retunes_its_state_machine(in_domain):
    from his_controller_node.supervisor_node import SupervisorNode
    node = _in_process(SupervisorNode, ['-p', 'dwell_time_s:=1'])   # an integer for a double
    try:
        assert node.sup.p.dwell_time_s == 1.0
        for name, value in (('dwell_time_s', 0.25), ('ratio_hysteresis', 0.2),
                            ('min_ratio', 0.4), ('pressure_limit_pa', 5e6)):
            assert _set(node, name, value).successful, name
            assert getattr(node.sup.p, name) == value == getattr(node.params, name)
        assert _set(node, 'alpha_J', 5.0).successful and node.p['alpha_J'] == 5.0
        assert _set(node, 'keepalive_s', 0.05).successful and node.p['keepalive_s'] == 0.05
        for name, value in (('dwell_time_s', 61.0), ('min_ratio', -0.1), ('alpha_J', 0.0)):
            assert not _set(node, name, value).successful, name
        assert node.sup.p.dwell_time_s == 0.25
        res = _set(node, 'switch_time_s', 0.01)      # valve hardware: read-only
        assert not res.successful and 'read-only' in res.reason
        assert node.sup.p.switch_time_s != 0.01
        assert _set(node, 'diagnostics_period_s', 0.5).successful
        assert node.diag._timer.timer_period_ns == 500_000_000
        assert not _set(node, 'diagnostics_period_s', 0.0).successful
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def test_controller_output_scale_and_rates(in_domain):
    from his_controller_node.controller_node import ControllerNode, config_input
    node = _in_process(ControllerNode, ['-p', 'gains_file:=shipped'])
    try:
        assert node.describe_parameter('gains_file').read_only
        assert not node.describe_parameter('output_scale').read_only
        # the command of one roll-configured sample, at output_scale 1 and 0.5
        from his_msgs.msg import CircuitConfig
        state = vehicle_state(5, 10**9, np.random.default_rng(5))
        state.q = [0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0]    # body roll
        state.q_dot = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0]
        cfg = CircuitConfig(config=CircuitConfig.ROLL, pressure_scale=1.0, switching=False)
        cfg.header.stamp = state.header.stamp

        def pressure():
            node._control(state, config_input(cfg), None, time.perf_counter())
            assert node.cmd.enabled, node.fault
            return node.cmd.pressure
        full = pressure()
        assert full != 0.0
        assert _set(node, 'output_scale', 0.5).successful and node.p['output_scale'] == 0.5
        assert pressure() == 0.5 * full               # u = scale * sat(-K x), eq 5.1
        assert _set(node, 'status_every', 1).successful and node.p['status_every'] == 1
        for name, value in (('output_scale', 1.5), ('status_every', 0)):
            assert not _set(node, name, value).successful, name
        assert not _set(node, 'architecture', 'full_active').successful
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


NODE_MODULES = ('his_plant_node.plant_node', 'his_mem_node.mem_node', 'his_mem_node.nn_node',
                'his_controller_node.supervisor_node', 'his_controller_node.controller_node',
                'his_ros.recorder_node', 'his_ros.bag_player', 'rig_bridge_node.bridge_node')
#: issue 17: structural parameters stay read-only (names or suffixes)
STRUCTURAL = ('vehicle', 'gains_file', 'model', 'full_car_model', 'architecture', 'qos', 'dt_s',
              'executor', 'switch_time_s', 'ramp_down_s', 'ramp_up_s', '_topic', 'driver')


@pytest.mark.parametrize('module', NODE_MODULES)
def test_every_numeric_parameter_has_a_range_and_structure_is_read_only(module):
    import importlib

    from his_ros.params import descriptor
    for spec in importlib.import_module(module).SPECS:
        desc = descriptor(spec)
        if spec.type is float:
            assert spec.min is not None and spec.max is not None, spec.name
            assert desc.floating_point_range[0].from_value == spec.min
        if spec.type is int:
            assert spec.min is not None and spec.max is not None, spec.name
            assert desc.integer_range[0].to_value == spec.max
        if spec.type in ('float[]', 'int[]'):
            assert spec.min is not None and spec.max is not None, spec.name
        if spec.name in STRUCTURAL or spec.name.endswith(STRUCTURAL):
            assert spec.read_only and desc.read_only, spec.name
        assert desc.read_only == spec.read_only


def test_declare_in_two_calls_widens_checks_and_suggests(in_domain):
    from rclpy.node import Node

    from his.errors import ParameterError
    from his_ros.params import Param, check_overrides, declare
    rclpy.init(args=['test', '--ros-args', '-p', 'b:=3', '-p', 'bb:=1.0'])
    node = Node('two_calls')
    changes = []
    try:
        first = declare(node, [Param('a', 1.0, float, 'a (-)', min=0.0, max=10.0,
                                     read_only=False)], strict=False)
        second = declare(node, [Param('b', 2.0, float, 'b (-)', min=0.0, max=10.0,
                                      read_only=False), Param('n', 1, int, 'n', min=1, max=9)],
                         validate=lambda p: '' if p['b'] > 1 else 'b must exceed 1',
                         on_change=changes.append, strict=False)
        assert second['b'] == 3.0 and isinstance(second['b'], float)   # -p b:=3
        assert _set(node, 'a', 4).successful and first['a'] == 4.0      # int for a double
        assert _set(node, 'b', 5).successful and second['b'] == 5.0
        assert changes == [{'b': 5.0}]
        res = _set(node, 'b', 0.5)
        assert not res.successful and res.reason == 'b must exceed 1' and second['b'] == 5.0
        assert not _set(node, 'n', 2).successful                           # read-only
        with pytest.raises(ParameterError, match=r"unknown parameter 'bb' \(did you mean 'b'\?\)"):
            check_overrides(node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
