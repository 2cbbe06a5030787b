"""his_ros.cdr against rclpy's own CDR (the reference: rmw_fastrtps' serialize_message /
deserialize_message of the generated type support), for every message type the 1 kHz
topics carry raw, with seeded random contents and strings of every length modulo 8 (the
alignment after a string depends on its length)."""

import numpy as np
import pytest

pytest.importorskip('rclpy')
from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from his_msgs.msg import (  # noqa: E402
    CircuitConfig,
    ModeEnergy,
    ServoCommand,
    SuspensionMeasurement,
    VehicleState,
)
from his_ros.cdr import Codec, codec  # noqa: E402

TYPES = (VehicleState, SuspensionMeasurement, ModeEnergy, ServoCommand)


def random_message(cls, rng, n_str):
    """A message of ``cls`` with random values in every field and strings of n_str bytes."""
    msg = cls()
    c = codec(cls)
    for path, kind, prim, count in c.leaves:
        owner = msg
        for name in path[:-1]:
            owner = getattr(owner, name)
        name = path[-1]
        if kind == 'string':
            value = ''.join(rng.choice(list('abcxyz_/0')) for _ in range(n_str))
        elif kind == 'array':
            if prim == 'double':
                value = rng.normal(size=count) * 10.0 ** rng.integers(-3, 6)
            elif prim == 'boolean':
                value = [bool(b) for b in rng.integers(0, 2, count)]
            else:
                value = [int(v) for v in rng.integers(0, 200, count)]
        elif prim == 'double':
            value = float(rng.normal() * 1e3)
        elif prim == 'boolean':
            value = bool(rng.integers(0, 2))
        elif prim == 'int32':
            value = int(rng.integers(-2**31, 2**31 - 1))
        elif prim in ('uint32', 'uint64'):
            value = int(rng.integers(0, 2**32 - 1))
        else:
            value = int(rng.integers(0, 200))
        setattr(owner, name, value)
    return msg


def same(rec, msg, cls):
    for path, kind, _, _ in codec(cls).leaves:
        a, b = rec, msg
        for name in path:
            a, b = getattr(a, name), getattr(b, name)
        if kind == 'array':
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=str(path))
        else:
            assert a == b, (path, a, b)


@pytest.mark.parametrize('cls', TYPES, ids=lambda c: c.__name__)
@pytest.mark.parametrize('n_str', range(9))
def test_pack_equals_rclpy_serialize(cls, n_str):
    """Same length and the same message for rclpy (Fast CDR leaves its padding bytes
    unwritten, so the bytes are compared through rclpy's deserializer)."""
    rng = np.random.default_rng(100 + n_str)
    msg = random_message(cls, rng, n_str)
    ours = codec(cls).pack(msg)
    assert len(ours) == len(serialize_message(msg))
    same(deserialize_message(ours, cls), msg, cls)


@pytest.mark.parametrize('cls', TYPES, ids=lambda c: c.__name__)
@pytest.mark.parametrize('n_str', (0, 3, 7))
def test_unpack_equals_rclpy_deserialize(cls, n_str):
    rng = np.random.default_rng(200 + n_str)
    data = serialize_message(random_message(cls, rng, n_str))
    rec = codec(cls).unpack(data)
    same(rec, deserialize_message(data, cls), cls)
    assert codec(cls).peek_index(data) == rec.sample_index
    # a record packs back to the same message, and a default record to rclpy's default
    same(deserialize_message(codec(cls).pack(rec), cls), rec, cls)
    same(deserialize_message(codec(cls).pack(codec(cls).new()), cls), cls(), cls)


def test_record_with_a_time_message_stamp():
    """A record may hold a builtin_interfaces Time (ns_to_stamp) as its stamp."""
    rec = codec(ServoCommand).new()
    rec.header.stamp = Time(sec=12, nanosec=345)
    msg = deserialize_message(codec(ServoCommand).pack(rec), ServoCommand)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)


@pytest.mark.parametrize('cut', (0, 3, 4, 10, 40, -1))
def test_truncated_or_foreign_payload_is_a_value_error(cut):
    data = bytes(serialize_message(random_message(VehicleState, np.random.default_rng(1), 5)))
    bad = data[:cut]
    with pytest.raises(ValueError):
        codec(VehicleState).unpack(bad)
    with pytest.raises(ValueError):                       # big-endian encapsulation
        codec(VehicleState).unpack(b'\x00\x00\x00\x00' + data[4:])


def test_sequence_fields_are_refused():
    with pytest.raises(TypeError, match='faults'):        # string[] faults
        Codec(CircuitConfig)
