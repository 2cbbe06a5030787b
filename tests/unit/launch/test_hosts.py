"""``hosts:`` of a stack file and ``his launch --host`` (his.launch.hosts)."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from his.errors import StackError
from his.launch import load_stack
from his.launch.hosts import for_host

REPO = Path(__file__).resolve().parents[3]
NODES = [{'name': n, 'package': 'fakepkg', 'executable': 'fake_node'}
         for n in ('plant', 'mem', 'controller', 'recorder')]
HOSTS = {'rig': ['plant'], 'control': ['controller', 'mem'], 'operator': ['recorder']}


def _stack(tmp_path, hosts):
    path = tmp_path / 'stack.yaml'
    data = {'name': 'three', 'nodes': NODES}
    if hosts is not None:
        data['hosts'] = hosts
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_each_host_gets_its_nodes_in_stack_order(tmp_path):
    stack = load_stack(_stack(tmp_path, HOSTS))
    assert stack.hosts == {'rig': ('plant',), 'control': ('mem', 'controller'),
                           'operator': ('recorder',)}
    part = for_host(stack, 'control')
    assert [n.name for n in part.nodes] == ['mem', 'controller']       # order of nodes:
    # every node on exactly one host: the parts partition the stack
    parts = [n.name for h in stack.hosts for n in for_host(stack, h).nodes]
    assert sorted(parts) == sorted(n['name'] for n in NODES)


@pytest.mark.parametrize('hosts, message', [
    ({'rig': ['plant', 'mem'], 'control': ['mem', 'controller'], 'operator': ['recorder']},
     "node 'mem' is on two hosts, 'rig' and 'control'"),
    ({'rig': ['plant'], 'control': ['controller']}, r"node\(s\) \['mem', 'recorder'\] are on no "
                                                     'host'),
    ({'rig': ['plant', 'ghost'], 'control': ['mem', 'controller', 'recorder']},
     "unknown node 'ghost'"),
    ({'rig pc': NODES}, 'host name'),
    ({'rig': 'plant mem'}, 'unknown node'),
    ({'rig': [1]}, 'expected a list of node names'),
    ({}, 'non-empty mapping'),
    (['rig'], 'non-empty mapping'),
])
def test_bad_hosts_mapping_is_a_clear_error(tmp_path, hosts, message):
    with pytest.raises(StackError, match=message):
        load_stack(_stack(tmp_path, hosts))


def test_unknown_host_and_no_mapping(tmp_path):
    stack = load_stack(_stack(tmp_path, HOSTS))
    with pytest.raises(StackError, match=r"no host 'ctrl'; hosts: \['rig', 'control', "
                                         r"'operator'\]"):
        for_host(stack, 'ctrl')
    with pytest.raises(StackError, match='has no hosts: mapping'):
        for_host(load_stack(_stack(tmp_path, None)), 'rig')


def _his(*args):
    return subprocess.run([sys.executable, '-m', 'his.cli', *args], cwd=REPO,
                          capture_output=True, text=True, timeout=120, check=False)


def test_cli_host_dry_run_and_errors():
    """The shipped three-host stack: each --host prints its own nodes; errors exit 2."""
    stack = REPO / 'stacks' / 'closed_loop_multihost.yaml'
    full = load_stack(stack)
    for host, names in full.hosts.items():
        r = _his('launch', str(stack), '--host', host, '--dry-run',
                 '--set', 'plant.duration_s=1.0')
        assert r.returncode == 0, r.stderr
        started = [line.split(']')[0].lstrip('[') for line in r.stdout.splitlines()
                   if line.startswith('[')]
        assert started == list(names), r.stdout
    r = _his('launch', str(stack), '--host', 'nowhere', '--dry-run')
    assert r.returncode == 2 and "no host 'nowhere'" in r.stderr
