"""Fixtures: a fake install prefix whose ``lib/fakepkg/fake_node`` behaves as told."""

import sys
import textwrap

import pytest

FAKE_NODE = textwrap.dedent('''\
    #!{python}
    """Fake node: MODE [ARGS] --ros-args ...; appends events to $FAKE_LOG."""
    import json, os, signal, sys, time
    argv = sys.argv[1:]
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    own, ros = argv[:cut], argv[cut + 1:]
    name = next((a.split(':=', 1)[1] for a in ros if a.startswith('__node:=')), 'anon')

    def event(what):
        with open(os.environ['FAKE_LOG'], 'a') as log:
            log.write(f'{{name}} {{what}}\\n')

    def on_int(signum, frame):
        event('sigint')
        if own[0] == 'trap':
            sys.exit(0)

    def on_term(signum, frame):
        event('sigterm-ignored')

    mode = own[0]
    print(json.dumps(ros), flush=True)
    print(f'hello from {{name}}', file=sys.stderr, flush=True)
    if mode in ('trap', 'ignore', 'stubborn'):
        signal.signal(signal.SIGINT, on_int if mode == 'trap' else
                      lambda s, f: event('sigint-ignored'))
    if mode == 'stubborn':
        signal.signal(signal.SIGTERM, on_term)
    event('start')
    if mode == 'run':
        time.sleep(float(own[1]))
        event('done')
        sys.exit(int(own[2]) if len(own) > 2 else 0)
    while True:
        time.sleep(0.01)
''')


@pytest.fixture
def fake_prefix(tmp_path):
    exe = tmp_path / 'install' / 'lib' / 'fakepkg' / 'fake_node'
    exe.parent.mkdir(parents=True)
    exe.write_text(FAKE_NODE.format(python=sys.executable))
    exe.chmod(0o755)
    return tmp_path / 'install'


@pytest.fixture
def fake_env(tmp_path, fake_prefix, monkeypatch):
    log = tmp_path / 'events.log'
    log.touch()
    monkeypatch.setenv('FAKE_LOG', str(log))
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(fake_prefix))
    return log
