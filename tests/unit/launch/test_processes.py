"""Process supervision: ordering, escalation, exit codes, node death, SIGINT forwarding."""

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from his.launch import load_stack, run_stack

SRC = Path(__file__).resolve().parents[3] / 'src'
HIS = [sys.executable, '-c', 'import sys; from his.cli import main; sys.exit(main(sys.argv[1:]))']


def _stack(tmp_path, nodes, name='test'):
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump({'name': name, 'nodes': [
        {'package': 'fakepkg', 'executable': 'fake_node', **n} for n in nodes]}))
    return path


def _events(log):
    return log.read_text().split('\n')[:-1]


def _run(tmp_path, nodes):
    out = io.StringIO()
    code = run_stack(load_stack(_stack(tmp_path, nodes)), out=out)
    return code, out.getvalue()


def test_ends_stack_then_stop_in_list_order(tmp_path, fake_env):
    code, out = _run(tmp_path, [
        {'name': 'producer', 'args': ['trap']},
        {'name': 'plant', 'args': ['run', '0.5'], 'ends_stack': True},
        {'name': 'controller', 'args': ['trap']},
        {'name': 'recorder', 'args': ['trap']},
    ])
    assert code == 0, out
    events = _events(fake_env)
    # processes are started in list order (their own start events may race)
    starts = [out.index(f'started {n} (pid') for n in ('producer', 'plant', 'controller',
                                                        'recorder')]
    assert starts == sorted(starts)
    assert sorted(events[:4]) == sorted(
        ['producer start', 'plant start', 'controller start', 'recorder start'])
    assert events[4:] == ['plant done', 'producer sigint', 'controller sigint', 'recorder sigint']
    # prefixed output (stdout and stderr of the children)
    assert '[plant] hello from plant' in out
    assert '[recorder] ["-r", "__node:=recorder"]' in out
    assert out.index('stopping producer') < out.index('stopping controller') < out.index(
        'stopping recorder')
    assert '-> exit 0' in out


def test_escalation_to_sigterm_and_sigkill(tmp_path, fake_env):
    code, out = _run(tmp_path, [
        {'name': 'plant', 'args': ['run', '0.2'], 'ends_stack': True},
        {'name': 'deaf', 'args': ['ignore'], 'stop_timeout_s': 0.3},
        {'name': 'stubborn', 'args': ['stubborn'], 'stop_timeout_s': 0.3},
    ])
    assert code == 1
    assert 'deaf still running 0.3 s after SIGINT: escalating to SIGTERM' in out
    assert 'deaf stopped (killed by SIGTERM)' in out
    assert 'stubborn still running 2 s after SIGTERM: escalating to SIGKILL' in out
    assert 'stubborn stopped (killed by SIGKILL)' in out
    events = _events(fake_env)
    assert events.index('deaf sigint-ignored') < events.index('stubborn sigint-ignored')
    assert 'stubborn sigterm-ignored' in events


def test_default_sigint_exit_counts_as_clean(tmp_path, fake_env):
    # no handler: Python dies of KeyboardInterrupt by re-raising SIGINT (-2)
    code, out = _run(tmp_path, [
        {'name': 'plant', 'args': ['run', '0.3'], 'ends_stack': True},
        {'name': 'plain', 'args': ['default']},
    ])
    assert code == 0, out
    assert 'plain stopped (killed by SIGINT)' in out


def test_node_death_stops_the_rest(tmp_path, fake_env):
    code, out = _run(tmp_path, [
        {'name': 'other', 'args': ['trap']},
        {'name': 'crasher', 'args': ['run', '0.3', '3']},
        {'name': 'plant', 'args': ['run', '30'], 'ends_stack': True},
        {'name': 'recorder', 'args': ['trap']},
    ])
    assert code == 1
    assert 'node crasher died (exit code 3)' in out
    events = _events(fake_env)
    assert 'crasher done' in events and 'plant done' not in events
    assert events.index('other sigint') < events.index('recorder sigint')


def test_all_nodes_exit_without_ends_stack(tmp_path, fake_env):
    code, out = _run(tmp_path, [
        {'name': 'a', 'args': ['run', '0.1']}, {'name': 'b', 'args': ['run', '0.2']}])
    assert code == 0, out
    assert 'every node exited' in out


def _wait_for(log, lines, timeout_s=20):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(line in _events(log) for line in lines):
            return
        time.sleep(0.05)
    raise AssertionError(f'{lines} not all in {_events(log)}')


def test_sigint_forwarding_from_terminal(tmp_path, fake_env, fake_prefix):
    stack = _stack(tmp_path, [
        {'name': 'first', 'args': ['trap']},
        {'name': 'second', 'args': ['trap'], 'start_delay_s': 0.1},
        {'name': 'recorder', 'args': ['trap']},
    ])
    env = dict(os.environ, PYTHONPATH=str(SRC))
    launcher = subprocess.Popen(
        [*HIS, 'launch', str(stack)], env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        _wait_for(fake_env, ['first start', 'second start', 'recorder start'])
        # what a terminal Ctrl-C does: SIGINT to the launcher's whole process group;
        # the nodes are in their own groups, so each must get exactly one SIGINT (ours)
        os.killpg(launcher.pid, signal.SIGINT)
        out, _ = launcher.communicate(timeout=30)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert launcher.returncode == 0, out
    events = _events(fake_env)
    assert [e for e in events if e.endswith('sigint')] == [
        'first sigint', 'second sigint', 'recorder sigint']
    assert 'received SIGINT' in out


def test_sigterm_to_launcher(tmp_path, fake_env):
    stack = _stack(tmp_path, [{'name': 'only', 'args': ['trap']}])
    env = dict(os.environ, PYTHONPATH=str(SRC))
    launcher = subprocess.Popen(
        [*HIS, 'launch', str(stack)], env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(fake_env, ['only start'])
        launcher.send_signal(signal.SIGTERM)
        out, _ = launcher.communicate(timeout=30)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert launcher.returncode == 0, out
    assert 'received SIGTERM' in out and 'only sigint' in _events(fake_env)
