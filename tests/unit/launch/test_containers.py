"""``container:`` groups of a stack: one process per group, each node's own command line."""

import pytest
import yaml

from his.errors import StackError
from his.launch import load_stack, node_command
from his.launch.containers import launch_units, without_containers


def _stack(tmp_path, fake_prefix, nodes, hosts=None):
    (fake_prefix / 'lib' / 'his_ros').mkdir(exist_ok=True)
    exe = fake_prefix / 'lib' / 'his_ros' / 'container'
    exe.write_text('#!/bin/sh\n')
    exe.chmod(0o755)
    data = {'name': 's', 'nodes': nodes}
    if hosts:
        data['hosts'] = hosts
    path = tmp_path / 'stack.yaml'
    path.write_text(yaml.safe_dump(data))
    return load_stack(path)


def _node(name, **kw):
    return {'name': name, 'package': 'fakepkg', 'executable': 'fake_node', **kw}


def test_group_is_one_process_with_every_node_command_line(tmp_path, fake_prefix):
    stack = _stack(tmp_path, fake_prefix, [
        _node('plant', container='loop', ends_stack=True, param_overrides={'dt_s': 0.001}),
        _node('probe'),
        _node('mem', container='loop', stop_timeout_s=9.0, remappings={'/a': '/b'}),
    ])
    units = launch_units(stack, [fake_prefix])
    assert [spec.name for spec, _, _ in units] == ['loop', 'probe']   # at its first node
    spec, argv, members = units[0]
    assert [m.name for m in members] == ['plant', 'mem']
    assert spec.ends_stack and spec.stop_timeout_s == 9.0
    assert argv[0].endswith('/lib/his_ros/container')
    i, j = argv.index('--node'), len(argv) - argv[::-1].index('--node') - 1
    plant = node_command(stack, stack.node('plant'), [fake_prefix])
    mem = node_command(stack, stack.node('mem'), [fake_prefix])
    assert argv[i:j] == ['--node', 'fakepkg/fake_node', *plant[plant.index('--ros-args'):]]
    assert argv[j:] == ['--node', 'fakepkg/fake_node', *mem[mem.index('--ros-args'):]]
    assert units[1][1] == node_command(stack, stack.node('probe'), [fake_prefix])


def test_without_containers_runs_one_process_per_node(tmp_path, fake_prefix):
    stack = _stack(tmp_path, fake_prefix, [_node('a', container='c'), _node('b', container='c')])
    assert [s.name for s, _, _ in launch_units(without_containers(stack), [fake_prefix])] \
        == ['a', 'b']


@pytest.mark.parametrize('nodes, hosts, match', [
    ([_node('a', container='a')], None, 'name of a node'),
    ([_node('a', container='c', env={'X': '1'}), _node('b', container='c', env={'X': '2'})],
     None, 'env X differently'),
    ([_node('a', container='c'), _node('b', container='c')], {'h1': ['a'], 'h2': ['b']},
     'several hosts'),
])
def test_group_errors(tmp_path, fake_prefix, nodes, hosts, match):
    stack = _stack(tmp_path, fake_prefix, nodes, hosts)
    with pytest.raises(StackError, match=match):
        launch_units(stack, [fake_prefix])


@pytest.mark.parametrize('value', ['', '1x', 'a b', 3])
def test_container_name_is_checked(tmp_path, fake_prefix, value):
    with pytest.raises(StackError, match='container'):
        _stack(tmp_path, fake_prefix, [_node('a', container=value)])
