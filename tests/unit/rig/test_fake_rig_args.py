"""The fake rig as a stack member: ``his launch`` appends ``--ros-args ...`` to its command
line, and ``-p NAME:=VALUE`` there (a stack's ``param_overrides``, ``--set fake_rig.NAME=V``)
sets the option ``--NAME`` over the stack's ``args``; everything else is ignored."""

import argparse

from his.rig.fake_rig import ros_overrides


def _parser():
    ap = argparse.ArgumentParser()
    ap.add_argument('--listen', default='127.0.0.1:47001')
    ap.add_argument('--key-file', default='')
    ap.add_argument('--duration', type=float, default=0.0)
    return ap


def test_parameters_of_options_become_options_and_the_rest_is_ignored():
    ros = ['-r', '__node:=fake_rig', '--params-file', '/x/config.yaml',
           '-p', 'key_file:=/k/rig.key', '-p', 'duration:=12.0', '-p', 'not_an_option:=1',
           '-p', 'listen:=127.0.0.1:5000', '-r', 'a:=b']
    assert ros_overrides(ros, _parser()) == [
        '--key-file', '/k/rig.key', '--duration', '12.0', '--listen', '127.0.0.1:5000']


def test_overrides_win_over_the_stacks_args():
    ap = _parser()
    argv = ['--duration', '3'] + ros_overrides(['-p', 'duration:=9'], ap)
    assert ap.parse_args(argv).duration == 9.0
    assert ros_overrides([], ap) == [] and ros_overrides(['-p'], ap) == []
