"""A node whose parameters are refused names itself in the error (issue 13, item 12).

The runner printed ``[node] error: ...`` when the node's constructor raised, as the node
object did not exist yet; the name now comes from the half-built node (after
``super().__init__``), so a remapped name is reported too.
"""

import subprocess

import pytest


@pytest.mark.parametrize('remap', [None, 'my_mem'])
def test_parameter_error_names_the_node(in_domain, remap):
    argv = ['mem_node', '--ros-args', '-p', 'alpha_J:=50.0', '-p', 'beta_J:=10.0']
    if remap:
        argv += ['-r', f'__node:={remap}']
    proc = subprocess.run(argv, env=in_domain, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    name = remap or 'mem_node'
    assert f'[{name}] error: beta_J = 10.0 must exceed alpha_J = 50.0' in proc.stderr
    assert '[node] error' not in proc.stderr and 'Traceback' not in proc.stderr
