"""his_ros.payload.payload_check against rosbags, the reader of our bags.

The recorder writes a payload only if the check passes, and a bag must hold only messages
that rosbags decodes (tests/fuzz/test_recorder.py). So: every payload rosbags refuses, the
check refuses; every payload rclpy serialised, the check accepts. Seeded mutations (cuts,
flipped bytes, random bytes) of VehicleState (a codec type), CircuitConfig (a string
sequence) and DiagnosticArray (a sequence of nested messages with strings).
"""

import random
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
pytest.importorskip('rosbags')
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

from his.bag.msgdefs import full_definition, split_definition  # noqa: E402
from his_msgs.msg import CircuitConfig, VehicleState  # noqa: E402
from his_ros.payload import payload_check  # noqa: E402

CASES = 1500
REPO = Path(__file__).resolve().parents[3]


def _messages(rng):
    yield 'his_msgs/msg/VehicleState', VehicleState, VehicleState(
        model_id=rng.choice(['', '7dof', 'x' * 40]), sample_index=rng.getrandbits(32))
    yield 'his_msgs/msg/CircuitConfig', CircuitConfig, CircuitConfig(
        reason=rng.choice(['', 'roll']), faults=['stale_input: x'] * rng.randrange(4))
    yield 'diagnostic_msgs/msg/DiagnosticArray', DiagnosticArray, DiagnosticArray(
        status=[DiagnosticStatus(name='/n', values=[KeyValue(key='k', value='v' * i)
                                                    for i in range(rng.randrange(4))])
                for _ in range(rng.randrange(3))])


def _mutate(raw, rng):
    raw = bytearray(raw)
    r = rng.random()
    if r < 0.3:
        return bytes(raw[:rng.randrange(len(raw))])
    if r < 0.8:
        for _ in range(rng.randrange(1, 5)):
            raw[rng.randrange(len(raw))] = rng.getrandbits(8)
        return bytes(raw)
    return bytes(raw[:4]) + bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 120)))


def test_the_check_refuses_whatever_rosbags_refuses():
    store = get_typestore(Stores.EMPTY)
    types = {}
    for name in ('his_msgs/msg/VehicleState', 'his_msgs/msg/CircuitConfig',
                 'diagnostic_msgs/msg/DiagnosticArray'):
        for sub, text in split_definition(name, full_definition(name)).items():
            types.update(get_types_from_msg(text, sub))
    store.register(types)
    rng = random.Random(31)
    refused = 0
    for _ in range(CASES // 3):
        for name, cls, msg in _messages(rng):
            check = payload_check(cls)
            raw = serialize_message(msg)
            check(raw)                                  # a real payload passes
            store.deserialize_cdr(raw, name)
            bad = _mutate(raw, rng)
            try:
                store.deserialize_cdr(bad, name)
            except Exception:  # noqa: BLE001 - rosbags raises several types
                refused += 1
                with pytest.raises(ValueError):
                    check(bad)
    assert refused > CASES // 10, refused               # the mutations do reach the case


def _with_strings(cls, n):
    """A default ``cls`` message with every string field (nested ones too, and one element
    in every sequence of strings) ``n`` bytes long."""
    msg = cls()
    for name, kind in cls.get_fields_and_field_types().items():
        if kind == 'string':
            setattr(msg, name, 'ab/_xyz9'[:n] if n <= 8 else 'x' * n)
        elif kind == 'sequence<string>':
            setattr(msg, name, ['q' * n])
        elif '/' in kind and not kind.startswith('sequence'):
            setattr(msg, name, _with_strings(type(getattr(msg, name)), n))
    return msg


@pytest.mark.parametrize('name', sorted(p.stem for p in
                                         (REPO / 'his_msgs' / 'msg').glob('*.msg')))
def test_every_rclpy_payload_of_every_his_type_passes(name):
    """Every type, strings of every length modulo 8 (0 included): the alignment after a
    string, and a short string as the last field, depend on it. The check once refused
    every ControllerStatus whose last string was shorter than 4 bytes (it asked for 8
    bytes after a string's aligned start, where an empty string takes 5), and the
    recorder dropped them as corrupt."""
    import importlib
    cls = getattr(importlib.import_module('his_msgs.msg'), name)
    check = payload_check(cls)
    for n in range(10):
        raw = serialize_message(_with_strings(cls, n))
        check(raw)
        with pytest.raises(ValueError):
            check(raw[:-1])                 # one byte short: the last field cut
