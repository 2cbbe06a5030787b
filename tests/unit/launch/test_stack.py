"""Stack file parsing, validation and node command lines."""

import io

import pytest
import yaml

from his.errors import StackError
from his.launch import load_stack, node_command, run_stack
from his.launch.stack import apply_overrides, resolve_executable


def _write(tmp_path, data, name='stack.yaml'):
    path = tmp_path / 'stacks' / name
    path.parent.mkdir(exist_ok=True)
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture
def params(tmp_path):
    cfg = tmp_path / 'config'
    cfg.mkdir()
    (cfg / 'all.yaml').write_text('plant:\n  ros__parameters:\n    duration_s: 1.0\n')
    (cfg / 'extra.yaml').write_text('plant:\n  ros__parameters:\n    mass_kg: 2.0\n')
    return cfg


def test_argv_composition(tmp_path, fake_prefix, params):
    path = _write(tmp_path, {
        'name': 'demo', 'parameters': '../config/all.yaml',
        'nodes': [{
            'name': 'plant', 'package': 'fakepkg', 'executable': 'fake_node',
            'parameters': ['../config/extra.yaml'], 'args': ['run', 0.1],
            'param_overrides': {'duration_s': 5.0, 'flag': True, 'gains': [1, 2]},
            'remappings': {'/his/vehicle_state': '/plant/state'}, 'namespace': '/sim',
        }]})
    stack = load_stack(path)
    argv = node_command(stack, stack.nodes[0], [fake_prefix])
    assert argv == [
        str(fake_prefix / 'lib/fakepkg/fake_node'), 'run', '0.1', '--ros-args',
        '-r', '__node:=plant', '-r', '__ns:=/sim',
        '--params-file', str(params / 'all.yaml'), '--params-file', str(params / 'extra.yaml'),
        '-p', 'duration_s:=5.0', '-p', 'flag:=true', '-p', 'gains:=[1, 2]',
        '-r', '/his/vehicle_state:=/plant/state']
    over = apply_overrides(stack, ['plant.duration_s=9', 'plant.new=x=y'])
    assert over.nodes[0].param_overrides['duration_s'] == '9'
    assert over.nodes[0].param_overrides['new'] == 'x=y'
    assert stack.nodes[0].param_overrides['duration_s'] == 5.0  # original untouched
    out = io.StringIO()
    assert run_stack(stack, ['plant.duration_s=9'], prefixes=[fake_prefix], out=out,
                     dry_run=True) == 0
    assert '-p duration_s:=9' in out.getvalue() and out.getvalue().startswith('[plant]')


def test_defaults(tmp_path):
    stack = load_stack(_write(tmp_path, {'name': 's', 'nodes': [
        {'name': 'a', 'package': 'p', 'executable': 'e'}]}))
    node = stack.nodes[0]
    assert (node.ends_stack, node.stop_timeout_s, node.start_delay_s) == (False, 5.0, 0.0)
    assert stack.parameters is None and node.parameters == ()


@pytest.mark.parametrize('data, match', [
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e'}], 'extra': 1},
     "unknown key.*'extra'"),
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e', 'colour': 1}]},
     r"nodes\[0\].*unknown key.*'colour'"),
    ({'name': 's', 'nodes': [{'name': 'a', 'executable': 'e'}]}, r'nodes\[0\]\.package'),
    ({'name': 's', 'nodes': [{'package': 'p', 'executable': 'e'}]}, r'nodes\[0\]\.name'),
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p'}]}, r'nodes\[0\]\.executable'),
    ({'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e'}]}, 'name: required'),
    ({'name': 's', 'nodes': []}, 'nodes: required'),
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e'},
                             {'name': 'a', 'package': 'q', 'executable': 'f'}]},
     r"nodes\[1\]\.name.*duplicate node name 'a'"),
    ({'name': 's', 'parameters': 'nope.yaml',
      'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e'}]}, "'nope.yaml' does not exist"),
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e',
                              'parameters': ['missing.yaml']}]}, "'missing.yaml' does not exist"),
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e',
                              'stop_timeout_s': -1}]}, 'stop_timeout_s'),
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e',
                              'ends_stack': 'yes'}]}, 'ends_stack'),
    ({'name': 's', 'nodes': [{'name': 'a-b', 'package': 'p', 'executable': 'e'}]},
     'not a valid ROS node name'),
    ({'name': 's', 'nodes': [{'name': 'a', 'package': 'p', 'executable': 'e',
                              'namespace': 'sim'}]}, 'namespace'),
])
def test_validation_errors(tmp_path, data, match):
    with pytest.raises(StackError, match=match):
        load_stack(_write(tmp_path, data))


def test_file_errors(tmp_path):
    with pytest.raises(StackError, match='cannot be read'):
        load_stack(tmp_path / 'absent.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: [unclosed\n')
    with pytest.raises(StackError, match='not valid YAML'):
        load_stack(bad)


def test_bad_overrides(tmp_path):
    stack = load_stack(_write(tmp_path, {'name': 's', 'nodes': [
        {'name': 'a', 'package': 'p', 'executable': 'e'}]}))
    with pytest.raises(StackError, match="no node 'b'"):
        apply_overrides(stack, ['b.x=1'])
    with pytest.raises(StackError, match='NODE.PARAM=VALUE'):
        apply_overrides(stack, ['a.x'])


def test_executable_not_found(tmp_path, fake_prefix):
    with pytest.raises(StackError) as err:
        resolve_executable('fakepkg', 'nothere', [fake_prefix, tmp_path / 'other'])
    text = str(err.value)
    assert 'fakepkg' in text and 'nothere' in text
    assert str(fake_prefix) in text and str(tmp_path / 'other') in text


def test_cli_exit_2_on_stack_error(tmp_path, capsys):
    from his.cli import main
    path = _write(tmp_path, {'name': 's', 'nodes': [{'name': 'a', 'package': 'p'}]})
    assert main(['launch', str(path)]) == 2
    assert 'executable' in capsys.readouterr().err
